#!/usr/bin/env bash
# The main job, end to end: build the engine and the FMU, solve the benchmark's periodic
# steady state with the engine, then drive the packaged FMU through fmpy at 600 rpm with
# crank input signals. Everything at the defaults (12 elements per link, level stiffened:
# README, "Defaults"); the seed's 18-dof linear model, the paper's reproduction, once more
# with the engine for comparison. Outputs in out/:
#   FourBarKED.fmu   the angle-driven FMU (FourBarKED_Torque.fmu: the torque-driven one)
#   steady.csv       `ked steady`: periodic steady state at 1-degree steps (the defaults)
#   steady_seed.csv  the same of the seed's model (--elements-per-link 1 --level linear)
#   benchmark.csv    fmpy time history (units in the header)
#   benchmark.png    rocker midspan stress over crank angle (FMU vs steady state)
# Ends with the headline figures: the peak rocker-midspan stress of the FMU, of the engine and
# of the seed's model. About 10 s here after the build (8.8 s measured; 20 revolutions
# through fmpy at the defaults: 1.5 s).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
mkdir -p out
echo "== building (cargo build --release)" >&2
cargo build --release --locked
ked=target/release/ked
started=$SECONDS
echo "== exporting the FMU" >&2
"$ked" export -o out/FourBarKED.fmu
"$ked" export --drive torque -o out/FourBarKED_Torque.fmu
echo "== periodic steady state with the engine (defaults; then the seed's model)" >&2
"$ked" steady --floquet -o out/steady.csv
"$ked" steady --elements-per-link 1 --level linear -o out/steady_seed.csv
python=$(scripts/setup-venv.sh | tail -n 1)
echo "== driving the FMU through fmpy" >&2
fmu_line=$("$python" scripts/simulate_benchmark.py out/FourBarKED.fmu --steady out/steady.csv \
  --csv out/benchmark.csv --png out/benchmark.png)
peak() {
  "$python" - "$1" <<'PY'
import sys
import numpy as np
t = np.genfromtxt(sys.argv[1], delimiter=",", names=True)
print("%.3f" % (np.max(np.abs(t["rocker_midspan_stress_Pa"])) / 1e6))
PY
}
echo "== headline (600 rpm, peak |rocker midspan stress|; $((SECONDS - started)) s after the build)"
echo "FMU, defaults (12 elements per link, level stiffened), through fmpy: ${fmu_line##*: }"
echo "ked steady, defaults: $(peak out/steady.csv) MPa (mesh-converged: 325.40 MPa)"
echo "ked steady, the seed's 18-dof linear model (the paper's): $(peak out/steady_seed.csv) MPa"
