#!/usr/bin/env bash
# Trains, evaluates and exports the bundled default model, start to finish, in one command:
#
#   trainer/scripts/train-bundled-model.sh
#
# 1. the default synthetic corpus (`synth-corpus`, 60 minutes, seed 0, espeak-ng speech);
# 2. `prepare` (train/dev/test split by utterance, 20 fps features and motion);
# 3. the WGAN-GP with configs/default.toml for TRAIN_MINUTES (default 60) of wall-clock time;
# 4. the deterministic L1 baseline with the same config for BASELINE_MINUTES (default 15);
# 5. `eval` of both on the test split (report.md with plots in RUN/wgan/eval-test);
# 6. export of the WGAN's best dev-KDE checkpoint, with its evaluation in the manifest, to
#    crates/gesture-model/assets/default.{safetensors,json} (where the CLI and the web app
#    load it) and its golden file to crates/gesture-model/tests/data/.
#
# Environment: WORK (default trainer/runs/bundled) holds corpus, dataset and runs;
# CORPUS_MINUTES (default 60) sizes the corpus; EXPORT_DIR and GOLDEN_DIR move the export (for
# a dry run that must not replace the bundled model); NPROC > 1
# runs data parallel under torchrun (one process per GPU, or gloo processes on a CPU); EXTRA
# holds further `--set` options for both trainings, e.g. EXTRA="--set train.n_critic=5".
# The bundled model was trained with
#   TRAIN_MINUTES=125 BASELINE_MINUTES=12 OMP_NUM_THREADS=1 \
#   EXTRA="--set train.n_critic=5 --set train.batch_size=64 --set train.threads=1"
# (in three sittings: the limit counts the run's whole training time, so running the script
# again with a higher TRAIN_MINUTES resumes and continues the same run).
# (a step of the authors' batch 128 / n_critic 10 takes about 12 s on a 2-core CPU).
# Every step is skipped when its output exists, and a training that was interrupted resumes
# exactly, so the script can simply be run again.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
WORK="${WORK:-trainer/runs/bundled}"
TRAIN_MINUTES="${TRAIN_MINUTES:-60}"
BASELINE_MINUTES="${BASELINE_MINUTES:-15}"
CORPUS_MINUTES="${CORPUS_MINUTES:-60}"
EXPORT_DIR="${EXPORT_DIR:-crates/gesture-model/assets}"
GOLDEN_DIR="${GOLDEN_DIR:-crates/gesture-model/tests/data}"
NPROC="${NPROC:-1}"
EXTRA="${EXTRA:-}"
PY="$ROOT/trainer/.venv/bin/python"
GT=("$PY" -m gesticulate_trainer.cli)

[ -x target/release/gesticulate ] || cargo build --release -p gesticulate
mkdir -p "$WORK"
[ -f "$WORK/corpus/corpus.json" ] || "${GT[@]}" synth-corpus "$WORK/corpus" --minutes "$CORPUS_MINUTES" --seed 0
[ -f "$WORK/dataset/stats.json" ] || "${GT[@]}" prepare "$WORK/corpus" "$WORK/dataset"

train() {  # train RUN_DIR MINUTES [--set ...]
  local run="$1" minutes="$2"
  shift 2
  local launcher=("$PY" -m gesticulate_trainer.cli)
  if [ "$NPROC" -gt 1 ]; then
    launcher=("$PY" -m torch.distributed.run --standalone --nproc_per_node "$NPROC" -m gesticulate_trainer.cli)
  fi
  # shellcheck disable=SC2086  # EXTRA is a list of options
  if [ -f "$run/last.pt" ]; then
    "${launcher[@]}" train --run-dir "$run" --resume --set "train.max_minutes=$minutes" $EXTRA "$@"
  else
    "${launcher[@]}" train --run-dir "$run" --dataset "$WORK/dataset" \
      --set train.steps=1000000 --set "train.max_minutes=$minutes" $EXTRA "$@"
  fi
}

train "$WORK/wgan" "$TRAIN_MINUTES"
train "$WORK/l1" "$BASELINE_MINUTES" --set train.objective=l1
# The baseline is evaluated at its last step: a deterministic model's dev KDE falls as it trains
# (its motion collapses towards the mean), so its "best" checkpoint is an early, untrained one.
"${GT[@]}" eval "$WORK/wgan/best.pt" "$WORK/l1/last.pt" --labels "WGAN-GP,L1 baseline" \
  --out "$WORK/wgan/eval-test"
# A resume at the time limit trains nothing more; it exports best.pt with the evaluation, in
# f16 (half the download for the web page; the golden file holds the f16-rounded model's outputs).
"${GT[@]}" train --run-dir "$WORK/wgan" --resume --quiet \
  --export "$EXPORT_DIR" --name default --dtype f16 --golden-dir "$GOLDEN_DIR" \
  --evaluation "$WORK/wgan/eval-test/results.json"
echo "report: $WORK/wgan/eval-test/report.md"
