#!/usr/bin/env bash
# Runs every test: Rust unit and integration tests (release profile for speed), then builds
# the FMU and runs the Python tests that drive it through fmpy. Fails on the first failure,
# and when pytest collects no test.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
echo "== building the test FMU examples/panicking_fmu.rs (tests/fmi_panic.rs loads it)" >&2
cargo build --release --locked --example panicking_fmu
echo "== Rust tests (cargo test --release)" >&2
cargo test --release --locked --all-targets
echo "== building the FMU" >&2
cargo build --release --locked
mkdir -p out
target/release/ked export -o out/FourBarKED.fmu
target/release/ked export --drive torque -o out/FourBarKED_Torque.fmu
python=$(scripts/setup-venv.sh | tail -n 1)
echo "== Python tests (pytest tests/python)" >&2
set +e
KED_FMU="$root/out/FourBarKED.fmu" KED_FMU_TORQUE="$root/out/FourBarKED_Torque.fmu" \
  KED_BIN="$root/target/release/ked" \
  "$python" -m pytest -q tests/python
status=$?
set -e
if [ "$status" -eq 5 ]; then
  echo "pytest collected no test: failing" >&2
  exit 1
fi
exit "$status"
