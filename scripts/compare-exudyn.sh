#!/usr/bin/env bash
# Independent cross-check of the benchmark with the general-purpose flexible multibody code
# Exudyn: marches the four-bar to its periodic steady state and compares the rocker midspan
# stress and the wall time with `ked steady`. Installs Exudyn into .venv-compare (pinned in
# requirements-compare.txt). Arguments go to scripts/compare_exudyn.py, e.g.
#   scripts/compare-exudyn.sh --elements-per-link 16 --exudyn-factor 4 --ked-geometric-stiffening
# With the single argument --check it runs the two configurations of the README's cross-check
# table and fails when a figure the README states for them (peak stresses and their difference,
# Exudyn's step count, the pointwise, RMS and torque differences of the text) differs from this
# run by more than half a unit of its last printed digit. Wall times are not checked.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv-compare/bin/python ]; then
    python3 -m venv .venv-compare
    .venv-compare/bin/pip install --quiet -r requirements-compare.txt
fi
cargo build --release --quiet --bin ked
if [ "${1:-}" = "--check" ]; then
    [ "$#" -eq 1 ] || { echo "compare-exudyn.sh: --check takes no other argument" >&2; exit 2; }
    out=$(mktemp -d)
    trap 'rm -rf "$out"' EXIT
    status=0
    .venv-compare/bin/python scripts/compare_exudyn.py --check-readme README.md \
        -o "$out/linear.csv" || status=1
    .venv-compare/bin/python scripts/compare_exudyn.py --check-readme README.md \
        --elements-per-link 16 --exudyn-factor 4 --ked-geometric-stiffening \
        -o "$out/stiffening.csv" || status=1
    if [ "$status" -ne 0 ]; then
        echo "compare-exudyn.sh --check: the README's cross-check figures drifted" >&2
    fi
    exit "$status"
fi
exec .venv-compare/bin/python scripts/compare_exudyn.py "$@"
