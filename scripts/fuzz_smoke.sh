#!/usr/bin/env bash
# Fuzzing smoke run (docs/fuzzing.md): each cargo-fuzz target (scene, state, fmi_calls) for a
# short time, starting from the committed corpus in fuzz/corpus/<target>/. Fails on any finding
# (panic, crash, hang, leak); the reproducer is left in fuzz/artifacts/<target>/.
#
# Needs a nightly toolchain and cargo-fuzz; installs cargo-fuzz when it is missing and crates.io
# is reachable, and otherwise skips with a message (exit 0).
#
#   FUZZ_SMOKE_SECONDS=45   seconds per target (default 45; scripts/test.sh uses 20)
#   FUZZ_SMOKE_TARGETS="scene state fmi_calls"
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cargo >/dev/null 2>&1 && [ -f "$HOME/.cargo/env" ]; then
  # shellcheck disable=SC1091
  . "$HOME/.cargo/env"
fi
seconds="${FUZZ_SMOKE_SECONDS:-45}"
targets="${FUZZ_SMOKE_TARGETS:-scene state fmi_calls}"

skip() {
  echo "== fuzz smoke: SKIPPED: $*"
  exit 0
}

command -v cargo >/dev/null 2>&1 || skip "no cargo"
if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "== fuzz smoke: installing a nightly toolchain"
  rustup toolchain install nightly --profile minimal >/dev/null 2>&1 ||
    skip "no nightly toolchain and rustup could not install one (rustup toolchain install nightly)"
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
  echo "== fuzz smoke: installing cargo-fuzz"
  cargo install cargo-fuzz --locked || skip "cargo-fuzz is not installed and could not be installed (crates.io unreachable?)"
fi

echo "== fuzz smoke: building the targets (cargo +nightly fuzz build)"
cargo +nightly fuzz build

work="$(mktemp -d "${TMPDIR:-/tmp}/ancf-fuzz-smoke.XXXXXX")"
trap 'rm -rf "$work"' EXIT
for t in $targets; do
  [ -d "fuzz/corpus/$t" ] || { echo "no corpus fuzz/corpus/$t" >&2; exit 1; }
  mkdir -p "$work/$t" "fuzz/artifacts/$t"
  dict=()
  [ -f "fuzz/dict/$t.dict" ] && dict=("-dict=fuzz/dict/$t.dict")
  echo "== fuzz smoke: $t for ${seconds}s"
  # new inputs go to the scratch directory (first); the committed corpus is only read
  if ! cargo +nightly fuzz run "$t" "$work/$t" "fuzz/corpus/$t" -- \
    -max_total_time="$seconds" -timeout=20 -rss_limit_mb=4096 -print_final_stats=1 \
    -artifact_prefix="fuzz/artifacts/$t/" ${dict[@]+"${dict[@]}"} 2>"$work/$t.log"; then
    tail -n 60 "$work/$t.log" >&2
    echo "== fuzz smoke: FINDING in $t (reproducer in fuzz/artifacts/$t/; see docs/fuzzing.md)" >&2
    exit 1
  fi
  grep -E '^stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)' "$work/$t.log" || true
done
echo "== fuzz smoke: no findings"
