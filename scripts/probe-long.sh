#!/usr/bin/env bash
# The reliability probes of issue 11 at full scale (the normal test command runs them short;
# see README, "Reliability probes"):
#   1. tests/fmi_threads.rs: 8 threads x (angle + torque instance), 30,000 steps each, bit for
#      bit against the same runs in one thread;
#   2. tests/fmi_sequences.rs: 44,000 random FMI 2.0 call sequences per FMU checked against
#      the standard's state machine;
#   3. tests/reliability.rs: 20,000 randomly damaged FMU-state blobs (10,000 per FMU) and
#      1,000,000 steps of 1 ms of the angle-driven FMU with every output finite and the
#      energy account within its O(h^2) bound;
#   4. valgrind memcheck (definite and indirect leaks are errors) and helgrind on the threads
#      test at its short scale.
# Usage: scripts/probe-long.sh     (about 50 minutes on the 2-core machine; prints progress
# and the figures of each probe; the full output goes to out/probe-long.log too). Fails when a
# probe fails; without valgrind, part 4 is skipped with a message (install it with the
# system's package manager, e.g. apt-get install valgrind).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
mkdir -p out
exec > >(tee out/probe-long.log) 2>&1

started=$(date +%s)
stamp() { echo "== [$(($(date +%s) - started)) s] $*"; }

stamp "building the test binaries (cargo test --release --no-run)"
binary() {
  cargo test --release --locked --no-run --test "$1" 2>&1 \
    | sed -n "s|.*(\(target/release/deps/$1-[0-9a-f]*\)).*|\1|p" | tail -n 1
}
threads=$(binary fmi_threads)
sequences=$(binary fmi_sequences)
reliability=$(binary reliability)
for b in "$threads" "$sequences" "$reliability"; do
  [ -x "$b" ] || { echo "test binary not found: '$b'" >&2; exit 1; }
done

run() {
  local what=$1
  shift
  stamp "$what"
  local t0=$SECONDS
  "$@"
  stamp "$what: passed in $((SECONDS - t0)) s"
}

export KED_PROBE_SCALE=full
run "threads, full scale" "$threads" --nocapture --test-threads=1 eight_threads
run "call sequences, full scale (both FMUs at once)" \
  "$sequences" --nocapture --test-threads=2 random_call_sequences
run "damaged FMU-state blobs, full scale" \
  "$reliability" --nocapture --exact randomly_damaged_state_blobs_are_refused_or_restored_with_finite_outputs
run "1,000,000 steps of the angle-driven FMU" \
  "$reliability" --nocapture --exact a_long_run_keeps_finite_outputs_and_closes_its_energy_account
unset KED_PROBE_SCALE

if command -v valgrind >/dev/null; then
  run "valgrind memcheck on the threads test (short scale)" \
    valgrind --leak-check=full --errors-for-leak-kinds=definite,indirect --error-exitcode=1 \
    "$threads" --test-threads=1 eight_threads
  run "valgrind helgrind on the threads test (short scale)" \
    valgrind --tool=helgrind --log-file=out/helgrind.log "$threads" --test-threads=1 eight_threads
  # Helgrind knows pthread's locks, not the futexes and atomics Rust's standard library
  # synchronizes with (thread bookkeeping, the test harness's channel and output capture), so
  # it reports those as possible races. A report counts only if a frame of its stacks is in
  # the FMU's code (libked_fmu.so, ked_fmu::); the others are counted and listed by function.
  stamp "helgrind reports, by whether the FMU's code is in them"
  python3 - out/helgrind.log <<'PY'
import re
import sys
from collections import Counter

text = open(sys.argv[1]).read()
reports = re.split(r"\n==\d+== ---+\n", text)
reports = [r for r in reports if "Possible data race" in r or "lock order" in r
           or "unlocked a not-locked" in r or "destroy" in r.lower() and "mutex" in r.lower()]
fmu = [r for r in reports if "libked_fmu" in r or "ked_fmu::" in r]
where = Counter()
for r in reports:
    frames = re.findall(r"(?:at|by) 0x[0-9A-F]+: (\S+)", r)
    where[frames[0] if frames else "?"] += 1
print(f"helgrind: {len(reports)} reports, {len(fmu)} with the FMU's code in their stacks")
for f, n in where.most_common(8):
    print(f"  {n:4d} first frame {f[:110]}")
if fmu:
    print(fmu[0])
    sys.exit(1)
PY
else
  stamp "valgrind is not installed: memcheck and helgrind SKIPPED (apt-get install valgrind)"
fi
stamp "all probes passed"
