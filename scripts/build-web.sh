#!/usr/bin/env bash
# Builds the browser app into web/dist/, a static site any web server can host:
#   pkg/      the wasm app (cargo --target wasm32-unknown-unknown, wasm-bindgen --target web,
#             then a wasm-opt pass when wasm-opt is on PATH)
#   js/       the thin JS glue (boot + automation API, the microphone's AudioWorklet)
#   model/    the bundled gesture model (manifest + safetensors)
#   avatar/   the default mannequin
# Expects the tools scripts/setup.sh installs (wasm32 target, wasm-bindgen-cli, binaryen).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export PATH="$HOME/.cargo/bin:$PATH"

say() { printf '\033[1m[build-web]\033[0m %s\n' "$*"; }

PROFILE="${WEB_PROFILE:-release}"
say "compiling the app for wasm32 ($PROFILE)"
if [ "$PROFILE" = release ]; then
  cargo build --locked --release --target wasm32-unknown-unknown -p gesticulate --lib
else
  cargo build --locked --target wasm32-unknown-unknown -p gesticulate --lib
fi
WASM="target/wasm32-unknown-unknown/$PROFILE/gesticulate.wasm"

DIST="web/dist"
rm -rf "$DIST"
mkdir -p "$DIST/pkg" "$DIST/js" "$DIST/model" "$DIST/avatar"

say "wasm-bindgen --target web"
wasm-bindgen --target web --no-typescript --remove-name-section --remove-producers-section \
  --out-dir "$DIST/pkg" "$WASM"

# Debian 12's binaryen 108 rewrites wasm-bindgen's externref table so that the page fails with
# "WebAssembly.Table.set(): Argument 1 is invalid for table"; the pass runs only with a newer
# binaryen (>= 117 assumed; not tried here).
WASM_OPT_VERSION="$(wasm-opt --version 2>/dev/null | awk '{print $3}' || true)"
if [ -n "$WASM_OPT_VERSION" ] && [ "${WASM_OPT_VERSION%%.*}" -lt 117 ] 2>/dev/null; then
  say "wasm-opt $WASM_OPT_VERSION is too old for wasm-bindgen's output (needs >= 117); skipping it"
elif command -v wasm-opt >/dev/null 2>&1; then
  say "wasm-opt -O2"
  # The features rustc's wasm32 target emits by default; older binaryen needs them spelled out.
  if wasm-opt -O2 \
    --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext \
    --enable-mutable-globals --enable-reference-types --enable-multivalue \
    "$DIST/pkg/gesticulate_bg.wasm" -o "$DIST/pkg/gesticulate_bg.opt.wasm"; then
    mv "$DIST/pkg/gesticulate_bg.opt.wasm" "$DIST/pkg/gesticulate_bg.wasm"
  else
    say "wasm-opt failed; keeping the unoptimised module"
    rm -f "$DIST/pkg/gesticulate_bg.opt.wasm"
  fi
else
  say "wasm-opt not found; skipping the size pass"
fi

cp web/index.html "$DIST/"
cp web/js/*.js "$DIST/js/"
cp crates/gesture-model/assets/default.json crates/gesture-model/assets/default.safetensors "$DIST/model/"
cp crates/avatar/assets/mannequin.glb "$DIST/avatar/"

say "web/dist is ready ($(du -sh "$DIST" | cut -f1)):"
find "$DIST" -type f -printf '  %-40P %s bytes\n' | sort
