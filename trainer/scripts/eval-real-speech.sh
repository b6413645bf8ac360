#!/usr/bin/env bash
# Evaluates models on real speech instead of the corpus' espeak-ng speech:
#
#   trainer/scripts/eval-real-speech.sh SPEECH_DIR OUT MODEL... [eval options, e.g. --labels]
#
# 1. `synth-corpus --speech SPEECH_DIR --no-espeak --takes 3`: the synthetic corpus generator's
#    gestures for each real WAV file, three takes each (OUT/corpus);
# 2. `prepare` with 30 % of the utterances in dev and 60 % in test (OUT/dataset), so that the
#    test split holds most of the speech;
# 3. `eval` of each MODEL (a checkpoint or an export such as
#    crates/gesture-model/assets/default.json) on that test split, against the corpus generator
#    re-sampled for the same speech (OUT/eval: report.md, results.json).
#
# The models never heard this speech unless it was in their corpus (`synth-corpus --speech`).
# CORPUS_SEED (default 0) seeds the gestures; the corpus is made once and reused.
set -euo pipefail
if [ $# -lt 3 ]; then
  sed -n 2,16p "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
SPEECH=$1 OUT=$2
shift 2
TRAIN="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/gesticulate-train"
if [ ! -f "$OUT/corpus/corpus.json" ]; then
  "$TRAIN" synth-corpus "$OUT/corpus" --speech "$SPEECH" --no-espeak --takes 3 \
    --minutes 600 --seed "${CORPUS_SEED:-0}" --quiet
fi
if [ ! -f "$OUT/dataset/dataset.json" ]; then
  "$TRAIN" prepare "$OUT/corpus" "$OUT/dataset" --dev-fraction 0.3 --test-fraction 0.6 --quiet
fi
exec "$TRAIN" eval "$@" --dataset "$OUT/dataset" --split test --out "$OUT/eval"
