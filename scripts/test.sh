#!/usr/bin/env bash
# The whole test suite: formatting, the Rust unit and integration tests (optimised dev
# profile, including the replay of the committed fuzz corpora), the FMU tests (C harness,
# valgrind, fmpy), and with ANCF_FUZZ_SMOKE=1 a short cargo-fuzz smoke run.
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
# The committed fuzz corpora are replayed by `cargo test` (tests/fuzz_corpus.rs). The random
# smoke run (cargo-fuzz, nightly) joins the default suite once the 10-minute runs of every
# target are clean (docs/fuzzing.md); until then it runs on request: ANCF_FUZZ_SMOKE=1.
if [ "${ANCF_FUZZ_SMOKE:-0}" = 1 ] && [ -x scripts/fuzz_smoke.sh ]; then
  echo "== fuzz smoke run (scripts/fuzz_smoke.sh)"
  FUZZ_SMOKE_SECONDS="${FUZZ_SMOKE_SECONDS:-20}" scripts/fuzz_smoke.sh
fi
echo "== all tests passed"
