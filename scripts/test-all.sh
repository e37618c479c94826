#!/usr/bin/env bash
# Runs every test: the Rust unit tests once in the debug profile (so that the debug_assert!s
# run), the developer documentation (no rustdoc warning), Rust unit and integration tests in
# the release profile (for speed), then builds the FMUs and the rust-fmi importer check and
# runs the Python tests that drive them through fmpy (and libcosim and rust-fmi), then the
# Exudyn cross-check of the README's figures (scripts/compare-exudyn.sh --check, about 4
# minutes here: every example in two configurations). Fails on the first failure, and when
# fewer tests ran than were collected less the declared skips (pytest: none collected, or all
# skipped, also fail; Rust: an ignored test fails).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
mkdir -p out

# Tests that may be skipped or ignored on purpose, one pytest node id or Rust test name a line,
# each with the reason in a comment. None today.
declared_skips=()

echo "== Rust unit tests, debug profile (cargo test --lib)" >&2
cargo test --locked --lib 2>&1 | tee out/cargo-test-debug.log
echo "== developer documentation without warnings (cargo doc --document-private-items)" >&2
RUSTDOCFLAGS="-D warnings" cargo doc --locked --no-deps --lib --document-private-items
echo "== building the test FMU examples/panicking_fmu.rs (tests/fmi_panic.rs loads it)" >&2
cargo build --release --locked --example panicking_fmu
echo "== Rust tests (cargo test --release)" >&2
cargo test --release --locked --all-targets 2>&1 | tee out/cargo-test-release.log
# Every `test result:` line says how many were ignored; only declared ones may be.
ignored=$(cat out/cargo-test-debug.log out/cargo-test-release.log \
  | sed -n 's/^test result: .* \([0-9][0-9]*\) ignored;.*/\1/p' | awk '{s += $1} END {print s + 0}')
if [ "$ignored" -gt "${#declared_skips[@]}" ]; then
  echo "Rust: $ignored tests ignored, ${#declared_skips[@]} declared: failing" >&2
  exit 1
fi

echo "== building the FMU" >&2
cargo build --release --locked
target/release/ked export -o out/FourBarKED.fmu
target/release/ked export --drive torque -o out/FourBarKED_Torque.fmu
python=$(scripts/setup-venv.sh | tail -n 1)
echo "== building the rust-fmi importer check (scripts/rust-fmi-driver.sh)" >&2
rust_fmi=$(scripts/rust-fmi-driver.sh | tail -n 1)
echo "== Python tests (pytest tests/python)" >&2
rm -f out/pytest.xml
set +e
KED_FMU="$root/out/FourBarKED.fmu" KED_FMU_TORQUE="$root/out/FourBarKED_Torque.fmu" \
  KED_BIN="$root/target/release/ked" KED_RUST_FMI="$rust_fmi" \
  "$python" -m pytest -q -rs --junitxml=out/pytest.xml tests/python
status=$?
set -e
if [ "$status" -eq 5 ]; then
  echo "pytest collected no test: failing" >&2
  exit 1
fi
if [ "$status" -ne 0 ]; then
  exit "$status"
fi
# Collected, skipped and run from the JUnit report: every skip must be declared, and the run
# count must reach the collected count less the declared skips.
"$python" - out/pytest.xml "${declared_skips[@]}" <<'PY'
import sys
import xml.etree.ElementTree as ET

report, declared = sys.argv[1], set(sys.argv[2:])
root = ET.parse(report).getroot()
suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
collected = sum(int(s.get("tests", 0)) for s in suites)
skipped = []
for case in root.iter("testcase"):
    if case.find("skipped") is not None:
        path = case.get("classname", "").replace(".", "/")
        skipped.append(f"{path}.py::{case.get('name')}")
ran = collected - len(skipped)
print(f"pytest: {collected} collected, {ran} ran, {len(skipped)} skipped "
      f"({len(declared)} declared)", file=sys.stderr)
undeclared = [s for s in skipped if s not in declared]
if undeclared or collected == 0 or ran < collected - len(declared):
    for s in undeclared:
        print(f"undeclared skip: {s}", file=sys.stderr)
    print("fewer Python tests ran than collected less the declared skips: failing",
          file=sys.stderr)
    sys.exit(1)
PY

echo "== Exudyn cross-check of the README (scripts/compare-exudyn.sh --check)" >&2
scripts/compare-exudyn.sh --check

# The linux64 binary with the glibc 2.17 baseline (cargo zigbuild): its glibc symbol versions,
# its debug info and its outputs against the normal build's (about 200 CPU-seconds cold). The
# cross builds of win64 and aarch64-linux build the standard library too (about 13 more
# CPU-minutes cold): KED_TEST_PLATFORMS=linux64,win64,aarch64-linux runs them here as well
# (README, "Platforms").
echo "== platform build and checks (scripts/export-all-platforms.sh --platform ${KED_TEST_PLATFORMS:-linux64})" >&2
scripts/export-all-platforms.sh --platform "${KED_TEST_PLATFORMS:-linux64}" --strict
