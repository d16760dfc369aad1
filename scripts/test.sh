#!/usr/bin/env bash
# The whole test suite: formatting, the Rust unit and integration tests (optimised dev
# profile, including the replay of the committed fuzz corpora), the FMU tests (C harness,
# valgrind, fmpy), and a short cargo-fuzz smoke run (20 s per target; ANCF_FUZZ_SMOKE=0 skips
# it).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cargo >/dev/null 2>&1 && [ -f "$HOME/.cargo/env" ]; then
  # shellcheck disable=SC1091
  . "$HOME/.cargo/env"
fi
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo test (Rust unit and integration tests)"
cargo test --workspace --all-targets
cargo test --workspace --doc
if [ -x tests/fmu/run.sh ]; then
  echo "== FMU tests (tests/fmu/run.sh)"
  tests/fmu/run.sh
fi
# The committed fuzz corpora and fixed findings are replayed by `cargo test`
# (tests/fuzz_corpus.rs); the smoke run mutates from them (cargo-fuzz, nightly; docs/fuzzing.md).
if [ "${ANCF_FUZZ_SMOKE:-1}" != 0 ] && [ -x scripts/fuzz_smoke.sh ]; then
  echo "== fuzz smoke run (scripts/fuzz_smoke.sh)"
  FUZZ_SMOKE_SECONDS="${FUZZ_SMOKE_SECONDS:-20}" scripts/fuzz_smoke.sh
fi
echo "== all tests passed"
