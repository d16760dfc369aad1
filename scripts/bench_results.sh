#!/usr/bin/env bash
# The cost of the VTK results: the Iso plate (4 s, 4000 steps) without results and with every
# 100th step written (all fields), alternating, REPEATS times each; prints the median and range
# of the run's thread CPU time (which includes the writing: it happens on the run's thread).
#
#   scripts/bench_results.sh [path/to/ancf-shell] [REPEATS]   (default target/release/ancf-shell, 7)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-$root/target/release/ancf-shell}"
repeats="${2:-7}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
scene="$root/fmu/scenes/iso_plate.json"
cpu() { "$@" | awk '/^cpu time/ {print $3}'; }
: > "$tmp/without"; : > "$tmp/with"
for _ in $(seq "$repeats"); do
  cpu "$bin" run "$scene" -q >> "$tmp/without"
  rm -rf "$tmp/out"
  cpu "$bin" run "$scene" -q --set "results={\"directory\":\"$tmp/out\",\"every\":100}" >> "$tmp/with"
done
files=$(ls "$tmp/out" | wc -l)
stats() { sort -g "$1" | awk '{v[NR]=$1} END {printf "%.3f (%.3f, %.3f)", (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2), v[1], v[NR]}'; }
m0=$(sort -g "$tmp/without" | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}')
m1=$(sort -g "$tmp/with" | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}')
echo "| without results | $(stats "$tmp/without") s |"
echo "| every 100th step ($files files) | $(stats "$tmp/with") s |"
awk -v a="$m0" -v b="$m1" 'BEGIN {printf "overhead of the medians: %+.2f %%\n", 100 * (b - a) / a}'
