#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs every test of Gesticulate: formatting and lints
# (rustfmt, clippy -D warnings, ruff), the Rust workspace tests (headless wgpu on lavapipe when
# no GPU is present), the wasm32 build, and the trainer's pytest suite.
set -euo pipefail
# Nothing here reads standard input; closing it keeps tools that probe stdin (rustc -) clean.
exec </dev/null

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# Each step's wall time, printed at the end (also when a step fails).
STEP_NAMES=()
STEP_STARTS=()
step() {
  STEP_NAMES+=("$*")
  STEP_STARTS+=("$(date +%s)")
  printf '\n\033[1m== %s\033[0m\n' "$*"
}
print_durations() {
  local rc=$? end i next
  end="$(date +%s)"
  printf '\n\033[1m== step durations\033[0m\n'
  for i in "${!STEP_NAMES[@]}"; do
    next="${STEP_STARTS[$((i + 1))]:-$end}"
    printf '%6ss  %s\n' "$((next - STEP_STARTS[i]))" "${STEP_NAMES[$i]}"
  done
  printf '%6ss  in all%s\n' "$((end - STEP_STARTS[0]))" "$([ "$rc" = 0 ] || echo " (failed, exit $rc)")"
}
trap print_durations EXIT

step "set-up (scripts/setup.sh)"
# shellcheck source=scripts/setup.sh
source "$ROOT/scripts/setup.sh"
cd "$ROOT"

# The real test assets (speech, avatars, motion capture) live outside the repository. Tests that
# need them skip where they are absent, except here: a run without them must fail, not pass by
# skipping (GESTICULATE_REQUIRE_DATA=1 makes every such test fail instead of skip).
export GESTICULATE_DATA_DIR="${GESTICULATE_DATA_DIR:-$(cd "$ROOT/.." && pwd)/shared/data}"
export GESTICULATE_REQUIRE_DATA="${GESTICULATE_REQUIRE_DATA:-1}"
if [ "$GESTICULATE_REQUIRE_DATA" = 1 ] && [ ! -d "$GESTICULATE_DATA_DIR/speech" ]; then
  echo "test.sh: the shared test data is missing: no $GESTICULATE_DATA_DIR/speech" \
    "(set GESTICULATE_DATA_DIR to its folder, or GESTICULATE_REQUIRE_DATA=0 to skip those tests)" >&2
  exit 1
fi

step "rustfmt"
cargo fmt --all -- --check

step "clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "cargo test (workspace)"
# setup.sh installed lavapipe, so a missing GPU adapter is a failure here, not a skip.
export GESTICULATE_REQUIRE_GPU="${GESTICULATE_REQUIRE_GPU:-1}"
cargo test --workspace --locked

step "wasm32 build, the fast CPU generator in wasm (Node.js)"
cargo build --locked --target wasm32-unknown-unknown -p prosody -p gesture-model -p bench-wasm
wasm-bindgen --target nodejs --out-dir target/bench-wasm-pkg \
  target/wasm32-unknown-unknown/debug/bench_wasm.wasm
node --test crates/bench-wasm/tests/

step "trainer: ruff"
trainer/.venv/bin/ruff check trainer
trainer/.venv/bin/ruff format --check trainer

step "trainer: pytest"
# The trainer gets its audio features from the Rust program; `cargo test` above built it (a
# separate `cargo build -p gesticulate` would resolve features differently and rebuild wgpu).
export GESTICULATE_BIN="$ROOT/target/debug/gesticulate"
[ -x "$GESTICULATE_BIN" ] || cargo build --locked -p gesticulate
(cd trainer && .venv/bin/python -m pytest -q)

step "web: wasm32 clippy, build the site, browser tests (headless Chromium)"
cargo clippy --locked --target wasm32-unknown-unknown -p gesticulate-web -- -D warnings
scripts/build-web.sh
(cd web && node --test --test-concurrency=1 tests/)

printf '\n\033[1m== all tests passed\033[0m\n'
