#!/usr/bin/env bash
# Creates (or updates) the Python virtual environment .venv with the pinned requirements.
# Usage: scripts/setup-venv.sh   (prints the venv's python path on the last line)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv="$root/.venv"
python=${PYTHON:-python3}
if [ ! -x "$venv/bin/python" ]; then
  echo "creating Python venv in $venv" >&2
  "$python" -m venv "$venv"
fi
stamp="$venv/.requirements.sha"
want=$(sha256sum "$root/requirements.txt" | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "installing pinned Python packages (requirements.txt)" >&2
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/requirements.txt" >&2
  echo "$want" > "$stamp"
fi
echo "$venv/bin/python"
