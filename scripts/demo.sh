#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh), builds the browser app into web/dist/
# (scripts/build-web.sh) and serves it on http://127.0.0.1:8080/ (PORT overrides).
# Open the address in a browser with WebGPU (Chrome, Edge; others get the CPU fallback),
# allow the microphone and talk, or drop an audio file onto the page.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/setup.sh
source "$ROOT/scripts/setup.sh"
cd "$ROOT"

"$ROOT/scripts/build-web.sh"

PORT="${PORT:-8080}"
echo
echo "Gesticulate is served at http://127.0.0.1:$PORT/  (Ctrl-C stops it)"
echo
# A static site: any web server works. The microphone needs a secure context, which
# http://127.0.0.1 (localhost) is.
exec python3 -m http.server "$PORT" --bind 127.0.0.1 --directory "$ROOT/web/dist"
