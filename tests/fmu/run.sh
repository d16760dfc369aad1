#!/usr/bin/env bash
# FMU tests: builds the library and the CLI, packages every bundled and test scene as an FMU
# into a temporary directory, and runs the Python tests (fmpy, fmu-manipulation-toolbox, the C
# harness with valgrind). Exits non-zero on any failure.
#
#   tests/fmu/run.sh [pytest args...]
#
# Environment: FMU_PROFILE=release (default) or dev; CARGO_TARGET_DIR is honoured; VENV (default
# .venv at the repository root) is created on first use.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
if ! command -v cargo >/dev/null 2>&1 && [ -f "$HOME/.cargo/env" ]; then
  # shellcheck disable=SC1091
  . "$HOME/.cargo/env"
fi
venv="${VENV:-$root/.venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import fmpy, pytest, dask.distributed, pandas" >/dev/null 2>&1; then
  "$venv/bin/pip" install --quiet fmpy pytest "dask[distributed]" pandas; "$venv/bin/pip" install --quiet pyarrow || echo "note: pyarrow did not install; the Parquet test will be skipped"
fi
if [ ! -x "$venv/bin/fmutool" ]; then
  "$venv/bin/pip" install --quiet fmu-manipulation-toolbox || echo "note: fmu-manipulation-toolbox did not install; fmutool checks will be skipped"
fi
# cmake builds the C++ example against the installed library (test_cpp_example.py)
if ! command -v cmake >/dev/null 2>&1 && [ ! -x "$venv/bin/cmake" ]; then
  "$venv/bin/pip" install --quiet cmake || echo "note: cmake did not install; the C++ example's CMake build will be skipped"
fi
# cbindgen checks that the committed include/ancf_shell.h is current (pinned version: the output
# of other versions may differ in form)
if ! command -v cbindgen >/dev/null 2>&1 && [ "${ANCF_SKIP_CBINDGEN:-0}" != 1 ]; then
  cargo install cbindgen --version =0.29.4 --locked --quiet || echo "note: cbindgen did not install; the header check will be skipped"
fi
profile="${FMU_PROFILE:-release}"
target="${CARGO_TARGET_DIR:-$root/target}"
if [ "$profile" = "release" ]; then
  cargo build --release --lib --bin ancf-shell
  out="$target/release"
else
  cargo build --lib --bin ancf-shell
  out="$target/debug"
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
export ANCF_SHELL_BIN="$out/ancf-shell"
# a copy: the test-panic build below may write the same file in the dev profile
cp "$out/libancf_shell.so" "$tmp/libancf_shell.so"
export ANCF_SHELL_LIB="$tmp/libancf_shell.so"
# A build of the library with the test-panic feature (an extra export that panics inside the FMI
# boundary), for the C harness's test of that boundary only; never packaged.
cargo build -p ancf-shell --lib --features test-panic
cp "$target/debug/libancf_shell.so" "$tmp/libancf_shell_test_panic.so"
export ANCF_SHELL_TEST_PANIC_LIB="$tmp/libancf_shell_test_panic.so"
for s in fmu/scenes/*.json tests/fmu/scenes/*.json; do
  "$ANCF_SHELL_BIN" package "$s" --out "$tmp/$(basename "$s" .json).fmu" --lib "$ANCF_SHELL_LIB" >/dev/null
  # and as FMI 3.0 (test_fmi3.py)
  "$ANCF_SHELL_BIN" package "$s" --out "$tmp/$(basename "$s" .json)_fmi3.fmu" --lib "$ANCF_SHELL_LIB" \
    --fmi-version 3 >/dev/null
done
export ANCF_FMU_DIR="$tmp"
export PATH="$venv/bin:$PATH"
cd tests/fmu
"$venv/bin/python" -m pytest -q -p no:cacheprovider "$@"
