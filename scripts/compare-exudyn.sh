#!/usr/bin/env bash
# Independent cross-check of ked with the general-purpose flexible multibody code Exudyn: marches
# a mechanism description (default: the benchmark four-bar) to its periodic steady state and
# compares the probes' stresses, the crank torque and the wall time with `ked steady`. Installs
# Exudyn, fmpy and scipy into .venv-compare (pinned in requirements-compare.txt; fmpy for
# scripts/bench_exudyn.py and compare_exudyn.py --energy-split, scipy for Exudyn's eigenvalue
# solver in scripts/compare_modes_exudyn.py). Arguments go to
# scripts/compare_exudyn.py, e.g.
#   scripts/compare-exudyn.sh --elements-per-link 16 --exudyn-factor 4 --ked-geometric-stiffening
#   scripts/compare-exudyn.sh --mechanism examples/slider_crank.json --elements-per-link 8
#   scripts/compare-exudyn.sh --elements-per-link 16 --exudyn-factor 4 --beta 1.5e-4 \
#       --ked-level exact --ked-integrator generalized-alpha
# With the single argument --check it runs the builder's self-test (welded bodies against beam
# theory), the natural frequencies of the README's table against Exudyn's eigenvalues
# (scripts/compare_modes_exudyn.py --check-readme), the two configurations of the README's four-bar table and, for every example in
# examples/*.json, the configurations of the README's examples table listed in CHECK_EXAMPLES
# below, and fails when a figure the README states for them differs from this run by more than
# half a unit of its last printed digit (the four-bar: peak stresses and their difference,
# Exudyn's step count, the pointwise, RMS and torque differences of the text; the examples: peak
# stresses, RMS stress gaps, torque gaps). Wall times are not checked.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv-compare/bin/python ]; then
    python3 -m venv .venv-compare
fi
if ! .venv-compare/bin/python -c "import exudyn, fmpy, scipy" 2>/dev/null; then
    .venv-compare/bin/python -m pip install --quiet -r requirements-compare.txt
fi
cargo build --release --quiet --bin ked
# Configurations of the examples' table checked by --check (ked elements per link, Exudyn
# factor, ked flags); the others of the table are left out to keep the check short.
CHECK_EXAMPLES=("8 2" "16 4 --ked-geometric-stiffening")
if [ "${1:-}" = "--check" ]; then
    [ "$#" -eq 1 ] || { echo "compare-exudyn.sh: --check takes no other argument" >&2; exit 2; }
    out=$(mktemp -d)
    trap 'rm -rf "$out"' EXIT
    status=0
    py=.venv-compare/bin/python
    $py scripts/compare_exudyn.py --self-test || status=1
    $py scripts/compare_modes_exudyn.py --check-readme README.md || status=1
    $py scripts/compare_exudyn.py --check-readme README.md \
        --elements-per-link 8 -o "$out/linear.csv" || status=1
    $py scripts/compare_exudyn.py --check-readme README.md \
        --elements-per-link 16 --exudyn-factor 4 --ked-geometric-stiffening \
        -o "$out/stiffening.csv" || status=1
    for example in examples/*.json; do
        for config in "${CHECK_EXAMPLES[@]}"; do
            read -r n factor flags <<<"$config"
            # shellcheck disable=SC2086
            $py scripts/compare_exudyn.py --check-readme README.md \
                --mechanism "$example" \
                --elements-per-link "$n" --exudyn-factor "$factor" ${flags:-} \
                -o "$out/$(basename "$example" .json)-$n.csv" || status=1
        done
    done
    if [ "$status" -ne 0 ]; then
        echo "compare-exudyn.sh --check: the README's cross-check figures drifted" >&2
    fi
    exit "$status"
fi
exec .venv-compare/bin/python scripts/compare_exudyn.py "$@"
