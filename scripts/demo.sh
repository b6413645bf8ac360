#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs the Gesticulate demo.
#
# The browser app is not built yet, so the demo runs the command-line program on a bundled
# example: it synthesises a spoken sentence with espeak-ng (or takes the WAV given as the first
# argument) and extracts its prosody, the features the gesture model reads.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/setup.sh
source "$ROOT/scripts/setup.sh"
cd "$ROOT"

cargo build --release --locked -p gesticulate
BIN="$ROOT/target/release/gesticulate"
OUT="$ROOT/target/demo"
mkdir -p "$OUT"

WAV="${1:-}"
if [ -z "$WAV" ]; then
  WAV="$OUT/example.wav"
  espeak-ng -v en-us -s 150 -w "$WAV" \
    "Hello! I am Gesticulate. When you talk, I listen to the rise and fall of your voice, and I move my hands along with it."
fi

echo
echo "Demo (command line; the browser app comes later): prosody of $WAV"
"$BIN" features "$WAV" --out "$OUT/features_10ms.csv"
"$BIN" features "$WAV" --rate 20 --out "$OUT/features_20fps.csv"
frames=$(($(wc -l <"$OUT/features_10ms.csv") - 1))
voiced=$(awk -F, 'NR > 1 && $5 == 1' "$OUT/features_10ms.csv" | wc -l)
echo "  10 ms frames: $frames ($voiced voiced) -> $OUT/features_10ms.csv"
echo "  20 fps model frames -> $OUT/features_20fps.csv"
echo
echo "First model frames (time_s, power_db, f0_semitone, voiced_fraction):"
head -n 12 "$OUT/features_20fps.csv" | column -t -s,
