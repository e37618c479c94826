#!/usr/bin/env bash
# Instructions per time step of the 18-dof benchmark in both drives (the angle drive at the
# three model levels, the torque drive at the three levels too), counted by callgrind
# (repeatable on a noisy machine, unlike timings). Runs benches/instructions.rs with 200 and
# 1200 steps and prints the difference per step.
# Usage: scripts/count-instructions.sh [ELEMENTS_PER_LINK]   (needs valgrind)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
elements=${1:-1}
if ! command -v valgrind >/dev/null; then
  echo "valgrind is needed (apt-get install valgrind)" >&2
  exit 1
fi
cargo build --release --locked --bench instructions >&2
binary=$(ls -t target/release/deps/instructions-* | grep -v '\.d$' | head -n 1)
count() {
  local out
  out=$(mktemp)
  valgrind --tool=callgrind --callgrind-out-file="$out" "$binary" "$1" "$2" "$elements" >/dev/null 2>&1
  awk '/^summary:/ {print $2}' "$out"
  rm -f "$out"
}
for drive in angle angle-stiffened angle-exact torque torque-stiffened torque-exact; do
  a=$(count "$drive" 200)
  b=$(count "$drive" 1200)
  echo "$drive drive, $elements element(s) per link: $(( (b - a) / 1000 )) instructions per step"
done
