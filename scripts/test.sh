#!/usr/bin/env bash
# The whole test suite: formatting, the Rust unit and integration tests (optimised dev
# profile), the FMU tests (C harness, valgrind, fmpy), then a short fuzzing smoke run.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cargo >/dev/null 2>&1 && [ -f "$HOME/.cargo/env" ]; then
  # shellcheck disable=SC1091
  . "$HOME/.cargo/env"
fi
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo test (Rust unit and integration tests)"
cargo test --all-targets
if [ -x tests/fmu/run.sh ]; then
  echo "== FMU tests (tests/fmu/run.sh)"
  tests/fmu/run.sh
fi
if [ -x scripts/fuzz_smoke.sh ]; then
  echo "== fuzz smoke run (scripts/fuzz_smoke.sh; the corpora are also replayed by cargo test)"
  FUZZ_SMOKE_SECONDS="${FUZZ_SMOKE_SECONDS:-20}" scripts/fuzz_smoke.sh
fi
echo "== all tests passed"
