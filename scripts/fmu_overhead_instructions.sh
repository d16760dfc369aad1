#!/usr/bin/env bash
# FMU adapter overhead in executed instructions (valgrind's callgrind counts them; this VM has
# no hardware counters for perf), which machine load does not disturb: the same steps through the FMU adapter (Instance::do_step) and on a bare
# Simulation, each at two step counts; the difference of the differences is the adapter's
# instructions per step (set-up cancels). Needs valgrind and a release build; under
# valgrind the kernel runs its AVX2 copy. About 2 minutes.
#
#   scripts/fmu_overhead_instructions.sh [SCENE DT]   (default: both report cases)
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/release/ancf-shell"
count() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" bench fmu-steps "$@" 2>&1 >/dev/null |
    awk '/Collected :/ {print $4}'
}
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(fmu/scenes/iso_plate.json 1e-3 fmu/scenes/ort_cylinder.json 2e-3)
echo "| scene | instructions per step, bare | instructions per step, adapter | adapter overhead |"
echo "|---|---|---|---|"
for ((i = 0; i < ${#cases[@]}; i += 2)); do
  s="${cases[i]}"; dt="${cases[i+1]}"
  b1=$(count bare "$s" "$dt" 50); b2=$(count bare "$s" "$dt" 250)
  a1=$(count adapter "$s" "$dt" 50); a2=$(count adapter "$s" "$dt" 250)
  python3 -c "
b=($b2-$b1)/200; a=($a2-$a1)/200
print(f'| $(basename "$s" .json) | {b:,.0f} | {a:,.0f} | {100*(a-b)/b:+.3f} % |')"
done
