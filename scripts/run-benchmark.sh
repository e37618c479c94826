#!/usr/bin/env bash
# The main job, end to end: build the engine and the FMU, solve the benchmark's periodic
# steady state with the engine, then drive the packaged FMU through fmpy at 600 rpm with
# crank input signals. Outputs in out/:
#   FourBarKED.fmu   the angle-driven FMU (FourBarKED_Torque.fmu: the torque-driven one)
#   steady.csv       `ked steady`: periodic steady state at 1-degree steps
#   benchmark.csv    fmpy time history (units in the header)
#   benchmark.png    rocker midspan stress over crank angle (FMU vs steady state)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
mkdir -p out
echo "== building (cargo build --release)" >&2
cargo build --release --locked
ked=target/release/ked
echo "== exporting the FMU" >&2
"$ked" export -o out/FourBarKED.fmu
"$ked" export --drive torque -o out/FourBarKED_Torque.fmu
echo "== periodic steady state with the engine" >&2
"$ked" steady --floquet -o out/steady.csv
python=$(scripts/setup-venv.sh | tail -n 1)
echo "== driving the FMU through fmpy" >&2
"$python" scripts/simulate_benchmark.py out/FourBarKED.fmu --steady out/steady.csv \
  --csv out/benchmark.csv --png out/benchmark.png
