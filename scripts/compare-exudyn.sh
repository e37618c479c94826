#!/usr/bin/env bash
# Independent cross-check of the benchmark with the general-purpose flexible multibody code
# Exudyn: marches the four-bar to its periodic steady state and compares the rocker midspan
# stress and the wall time with `ked steady`. Installs Exudyn into .venv-compare (pinned in
# requirements-compare.txt). Arguments go to scripts/compare_exudyn.py, e.g.
#   scripts/compare-exudyn.sh --elements-per-link 16 --exudyn-factor 4 --ked-geometric-stiffening
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv-compare/bin/python ]; then
    python3 -m venv .venv-compare
    .venv-compare/bin/pip install --quiet -r requirements-compare.txt
fi
cargo build --release --quiet --bin ked
exec .venv-compare/bin/python scripts/compare_exudyn.py "$@"
