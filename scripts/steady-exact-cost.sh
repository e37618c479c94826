#!/usr/bin/env bash
# Cost of the exact level's periodic steady state (`ked steady --level exact`) on the
# benchmark four-bar: the marches and the shooting's own time (as `ked` reports it) of RUNS
# runs with their median, the process's user CPU time, and, with valgrind, the instructions
# of one whole run (callgrind; machine-independent, unlike the times on a shared machine).
# Usage: scripts/steady-exact-cost.sh [ELEMENTS_PER_LINK [RUNS]]   (default 8 and 7)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
elements=${1:-8}
runs=${2:-7}
cargo build --release --locked --bin ked >&2
ked=target/release/ked
out=$(mktemp)
times=$(mktemp)
trap 'rm -f "$out" "$times"' EXIT
args=(steady --level exact --elements-per-link "$elements" -o "$out")
for _ in $(seq "$runs"); do
  line=$( { /usr/bin/time -f "user %U" "$ked" "${args[@]}"; } 2>&1 )
  shooting=$(echo "$line" | sed -n 's/.*residual \([^,]*\), \([0-9.]*\) s$/\2/p')
  marches=$(echo "$line" | sed -n 's/.* \([0-9]*\) marches of.*/\1/p')
  user=$(echo "$line" | sed -n 's/^user \([0-9.]*\)$/\1/p')
  echo "$shooting $user $marches" >>"$times"
  echo "run: $marches marches, shooting $shooting s, process user CPU $user s" >&2
done
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
echo "exact periodic state, $elements elements per link, $runs runs: $(cut -d' ' -f3 "$times" | sort -u | tr '\n' ' ')marches;" \
  "shooting median $(cut -d' ' -f1 "$times" | median) s (min $(cut -d' ' -f1 "$times" | sort -g | head -n 1) s)," \
  "process user CPU median $(cut -d' ' -f2 "$times" | median) s"
if command -v valgrind >/dev/null; then
  cg=$(mktemp)
  valgrind --tool=callgrind --callgrind-out-file="$cg" "$ked" "${args[@]}" >/dev/null 2>&1
  echo "instructions of one run (callgrind, the shooting and the sampled revolution): $(awk '/^summary:/ {print $2}' "$cg")"
  rm -f "$cg"
fi
