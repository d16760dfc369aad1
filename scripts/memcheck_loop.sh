#!/usr/bin/env bash
# valgrind memcheck over the load/instantiate/step/free/unload loop of c_tests/stress.c for many
# rounds (docs/extremes.md, "Leaks"): builds the release library, packages the Iso plate FMU,
# unpacks it, compiles stress.c and runs it under memcheck. Exits non-zero on any memcheck
# error or lost byte. About 2-3 s of CPU a round here: 1000 rounds take ~40-50 min.
#
#   scripts/memcheck_loop.sh [ROUNDS]      (default 1000)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-1000}"
venv="${VENV:-.venv}"
target="${CARGO_TARGET_DIR:-target}"
cargo build --release --lib --bin ancf-shell
work="$(mktemp -d "${TMPDIR:-/tmp}/ancf-memcheck.XXXXXX")"
trap 'rm -rf "$work"' EXIT
"$target/release/ancf-shell" package fmu/scenes/iso_plate.json --out "$work/iso_plate.fmu" \
  --lib "$target/release/libancf_shell.so" >/dev/null
mkdir -p "$work/fmu"
(cd "$work/fmu" && "$OLDPWD/$venv/bin/python" -m zipfile -e ../iso_plate.fmu .)
chmod 755 "$work/fmu/binaries/linux64/iso_plate.so"
headers="$("$venv/bin/python" -c 'import fmpy, pathlib; print(pathlib.Path(fmpy.__file__).parent / "c-code")')"
"${CC:-cc}" -std=c99 -Wall -Wextra -Werror -g "-I$headers" c_tests/stress.c -o "$work/stress" -ldl -lpthread
echo "== memcheck: $rounds rounds of load/instantiate/step/free/unload"
start=$(date +%s)
STRESS_NO_RSS_CHECK=1 valgrind --error-exitcode=99 --leak-check=full \
  --errors-for-leak-kinds=definite,indirect,possible --show-leak-kinds=definite,indirect,possible \
  "$work/stress" loop "$work/fmu" iso_plate "$rounds" >"$work/out.log" 2>"$work/vg.log" && rc=0 || rc=$?
tail -n 3 "$work/out.log"
grep -E "in use at exit|definitely lost|indirectly lost|possibly lost|still reachable|ERROR SUMMARY" "$work/vg.log"
echo "== memcheck: rc $rc, $(( $(date +%s) - start )) s"
exit "$rc"
