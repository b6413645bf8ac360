#!/usr/bin/env bash
# Builds the browser app into web/dist/, a static site any web server can host:
#   pkg/      the wasm app (cargo --target wasm32-unknown-unknown with the size-optimised `web`
#             profile, wasm-bindgen --target web, then wasm-opt -Oz)
#   js/       the thin JS glue (boot + automation API, the generation worker that instantiates the
#             same wasm module, the microphone's AudioWorklet)
#   model/    the bundled gesture model (manifest + safetensors)
#   avatar/   the default mannequin
# The wasm module, the weights and the mannequin are stored gzip-compressed (NAME.gz).
# Expects the tools scripts/setup.sh installs (wasm32 target, wasm-bindgen-cli, web/node_modules).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export PATH="$HOME/.cargo/bin:$PATH"

say() { printf '\033[1m[build-web]\033[0m %s\n' "$*"; }

# The `web` profile (root Cargo.toml: release, size-optimised, fat LTO) unless WEB_PROFILE names
# another (`dev` for a quick unoptimised build, `release`).
PROFILE="${WEB_PROFILE:-web}"
say "compiling the app for wasm32 (profile $PROFILE)"
cargo build --locked --profile "$PROFILE" --target wasm32-unknown-unknown -p gesticulate-web
OUT_DIR="$PROFILE"
[ "$PROFILE" = dev ] && OUT_DIR=debug
WASM="target/wasm32-unknown-unknown/$OUT_DIR/gesticulate_web.wasm"

DIST="web/dist"
rm -rf "$DIST"
mkdir -p "$DIST/pkg" "$DIST/js" "$DIST/model" "$DIST/avatar"

say "wasm-bindgen --target web"
wasm-bindgen --target web --out-name gesticulate --no-typescript --remove-name-section --remove-producers-section \
  --out-dir "$DIST/pkg" "$WASM"

# wasm-opt: the npm package `binaryen` pinned in web/package.json (setup.sh installs it), else a
# system wasm-opt of version 117 or later. Debian 12's binaryen 108 rewrites wasm-bindgen's
# externref table so that the page fails with "WebAssembly.Table.set(): Argument 1 is invalid for
# table", so an older one is never used. WASM_OPT=0 skips the pass.
WASM_OPT_BIN=""
if [ "${WASM_OPT:-1}" = 0 ]; then
  say "WASM_OPT=0: skipping wasm-opt"
elif [ -x web/node_modules/.bin/wasm-opt ]; then
  WASM_OPT_BIN=web/node_modules/.bin/wasm-opt
elif command -v wasm-opt >/dev/null 2>&1; then
  WASM_OPT_VERSION="$(wasm-opt --version 2>/dev/null | awk '{print $3}' || true)"
  if [ "${WASM_OPT_VERSION%%.*}" -ge 117 ] 2>/dev/null; then
    WASM_OPT_BIN=wasm-opt
  else
    say "wasm-opt ${WASM_OPT_VERSION:-of unknown version} is too old for wasm-bindgen's output (needs >= 117); skipping it"
  fi
else
  say "no wasm-opt (run scripts/setup.sh for web/node_modules/.bin/wasm-opt); skipping the size pass"
fi
# The pass takes minutes, so its output is kept in target/wasm-opt-cache/, keyed by the input
# module and the wasm-opt version: rebuilding an unchanged app skips it.
if [ -n "$WASM_OPT_BIN" ]; then
  WASM_OPT_ID="$("$WASM_OPT_BIN" --version)"
  CACHE_KEY="$( (sha256sum <"$DIST/pkg/gesticulate_bg.wasm"; echo "$WASM_OPT_ID -Oz") | sha256sum | cut -c1-64)"
  CACHED="target/wasm-opt-cache/$CACHE_KEY.wasm"
  if [ -f "$CACHED" ]; then
    say "$WASM_OPT_ID -Oz: unchanged module, reusing $CACHED"
    cp "$CACHED" "$DIST/pkg/gesticulate_bg.wasm"
  # The features rustc's wasm32 target emits by default, spelled out for wasm-opt, and simd128
  # (.cargo/config.toml).
  elif say "$WASM_OPT_ID -Oz" && "$WASM_OPT_BIN" -Oz \
    --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext \
    --enable-mutable-globals --enable-reference-types --enable-multivalue --enable-simd \
    "$DIST/pkg/gesticulate_bg.wasm" -o "$DIST/pkg/gesticulate_bg.opt.wasm"; then
    mv "$DIST/pkg/gesticulate_bg.opt.wasm" "$DIST/pkg/gesticulate_bg.wasm"
    rm -rf target/wasm-opt-cache
    mkdir -p target/wasm-opt-cache
    cp "$DIST/pkg/gesticulate_bg.wasm" "$CACHED"
  else
    say "wasm-opt failed; keeping the unoptimised module"
    rm -f "$DIST/pkg/gesticulate_bg.opt.wasm"
  fi
fi

cp web/index.html "$DIST/"
cp web/js/*.js "$DIST/js/"
cp crates/gesture-model/assets/default.json crates/gesture-model/assets/default.safetensors "$DIST/model/"
cp crates/avatar/assets/mannequin.glb "$DIST/avatar/"

# The large files are stored gzip-compressed (-n: no name or time, so builds are reproducible);
# js/main.js fetches `NAME.gz` and inflates it in the browser (DecompressionStream), so the
# first load is the compressed size on any static host.
for f in pkg/gesticulate_bg.wasm model/default.safetensors avatar/mannequin.glb; do
  gzip -9 -n "$DIST/$f"
done

say "web/dist is ready ($(du -sh "$DIST" | cut -f1)):"
find "$DIST" -type f -printf '  %-40P %s bytes\n' | sort
