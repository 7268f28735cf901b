#!/usr/bin/env bash
# One prepared GPU job (the device tool lends a GPU for ~10 minutes now and then; never depend on it):
# generate the data on all cores, train the shipped recipe from the shipped model, validate on another
# seed, fit the new model's second look, evaluate on a fresh seed with and without it, and leave the
# model, its logs and the numbers in one folder.
#
#   OUT=/tmp/out bash scripts/gpu_train.sh                       # on the device machine ($OUT comes back)
#   OUT=/tmp/out SCENES=8 VAL_SCENES=4 STEPS=4 LIST_LIMIT=20 bash scripts/gpu_train.sh   # a toy run, to test it on CPU
#   OUT=/tmp/out INIT=none bash scripts/gpu_train.sh             # from scratch with the shipped model's options
#   OUT=/tmp/out INIT=none DECODER=one bash scripts/gpu_train.sh # the same with one decoder block (the 30 ms target)
#
# INIT=none trains the shipped architecture and losses from scratch under AdamW, where FAG takes part from
# the start: every shipped model had it switched off by torch's Adam (docs/training.md, Study 22), and at
# 224 px and 10 000 steps a live FAG was no better than COG alone (Study 23), so this is the run that tests
# the paper's claim at the shipped scale; the default continues the shipped model (whose FAG stays shut).
#
# Budget (about 10 minutes in all): TIME_LIMIT seconds for training; the run checkpoints every 250
# steps and stops cleanly on SIGTERM, so `timeout` leaves a resumable run and a final model.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:?set OUT to the output folder}
G=${GRASPCLIP:-.venv/bin/graspclip}
PY=${PYTHON:-.venv/bin/python}
SCENES=${SCENES:-1500}
VAL_SCENES=${VAL_SCENES:-200}
STEPS=${STEPS:-20000}
BATCH=${BATCH:-32}
LR=${LR:-6e-4}  # the CPU recipe's 3e-4 at batch 8, scaled by sqrt(32 / 8)
INIT=${INIT:-src/graspclip/assets/model}
if [ "$INIT" = none ]; then  # the options src/graspclip/assets/model/config.json was trained with
  START=(--model-option input_size=320 --model-option tune_high=true --model-option tune_mid=true
         --model-option rank_weight=0.6 --model-option angle_label_sigma=2 --model-option target_weight=1)
else
  START=(--init "$INIT" --model-option decoding=preset)
fi
# DECODER=one: a single decoder block (from scratch only; docs/training.md, Studies 24-25: non-inferior to
# three from scratch, 22.9 against 30.6 ms for a new instruction; under a trained fusion it does not learn the angle).
DECODER=${DECODER:-preset}
if [ "$DECODER" = one ]; then
  [ "$INIT" = none ] || { echo "DECODER=one needs INIT=none: a new decoder under a trained fusion does not learn the angle (Study 25b)" >&2; exit 2; }
  START+=(--model-option 'decoder_dims=[16]' --model-option 'decoder_upsample=[1]')
elif [ "$DECODER" != preset ]; then
  echo "DECODER must be preset or one, got $DECODER" >&2; exit 2
fi
TIME_LIMIT=${TIME_LIMIT:-330}
RERANK_SCENES=${RERANK_SCENES:-600}  # the second look's lists (seed 8), as scripts/train_shipped_model.sh step 11
LIST_LIMIT=${LIST_LIMIT:-4000}
WORKERS=${WORKERS:-$(nproc)}
export MUJOCO_GL=${MUJOCO_GL:-egl}
mkdir -p "$OUT"
[ -x "$G" ] || bash scripts/setup.sh >"$OUT/setup.log" 2>&1
{ nvidia-smi --query-gpu=name,memory.total --format=csv,noheader 2>/dev/null || echo "no GPU"; nproc; } >"$OUT/hardware.txt"

t0=$(date +%s)
$G data generate --out data/main --scenes "$SCENES" --seed 0 --workers "$WORKERS" --no-progress
$G data generate --out data/val --scenes "$VAL_SCENES" --seed 1 --workers "$WORKERS" --no-progress
$G data generate --out data/fresh --scenes "$VAL_SCENES" --seed 2026 --workers "$WORKERS" --no-progress
$G data generate --out data/rerank --scenes "$RERANK_SCENES" --seed 8 --workers "$WORKERS" --no-progress
echo "data: $(( $(date +%s) - t0 )) s" >>"$OUT/timing.txt"

# The shipped recipe (docs/training.md), at the GPU's batch size and lr scaled with it (from scratch with INIT=none).
t0=$(date +%s)
timeout -s TERM "$TIME_LIMIT" $G train --data data/main --split scene "${START[@]}" \
  --out "$OUT/run" --steps "$STEPS" --batch-size "$BATCH" --lr "$LR" --seed 0 --val-data data/val \
  --eval-every 1000 --eval-samples 300 --log-every 50 --checkpoint-every 250 --num-workers 4 \
  --no-progress || true
# A stopped run has a checkpoint, not a final model: "train" again to the checkpoint's step finalises it.
if [ ! -d "$OUT/run/final" ]; then
  at=$($PY -c 'import json,sys; print(json.load(open(sys.argv[1]))["train"]["step"])' "$OUT/run/checkpoint/state.json")
  $G train --out "$OUT/run" --steps "$at" --no-progress
fi
echo "train: $(( $(date +%s) - t0 )) s" >>"$OUT/timing.txt"

# The new model's second look (the shipped recipe's step 11), beside its own files.
t0=$(date +%s)
$G second-look --model "$OUT/run/final" --objects-data data/main --lists-data data/rerank --top-k 3 \
  --list-limit "$LIST_LIMIT" >"$OUT/second_look.log" 2>&1
echo "second look: $(( $(date +%s) - t0 )) s" >>"$OUT/timing.txt"

# Read once: the fresh seed's scene-split test side, training and held-out templates.
$G eval --model "$OUT/run/final" --data data/fresh --split scene --limit 1000 --json >"$OUT/eval_fresh.json"
$G eval --model "$OUT/run/final" --data data/fresh --split scene --limit 1000 --templates heldout --json \
  >"$OUT/eval_fresh_heldout.json"
$G eval --model "$OUT/run/final" --data data/fresh --split scene --limit 1000 --second-look --json \
  >"$OUT/eval_fresh_look.json"
cp data/main/manifest.json "$OUT/manifest_main.json"
echo "done: $OUT"
