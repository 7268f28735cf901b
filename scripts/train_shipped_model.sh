#!/usr/bin/env bash
# Reproduce the shipped model (src/graspclip/assets/model): the exact commands that made it, on CPU.
# docs/training.md says why each choice is what it is. The runs live in training/ (committed: config,
# inputs, metrics, last checkpoint, final model), so each command below resumes where a stopped run
# stopped, also from a fresh clone; a finished run is skipped.
#
# Lineage: training/v1 is the model shipped before (8000 steps of batch 8 from scratch, one-hot angle
# labels, the recipe of this script's first version); phase 1 continues it with circular smooth angle
# labels and the auxiliary target-part head; phase 2 decays the learning rate; phase 3 (Study 5) feeds
# the same network 320-px images instead of 224 and continues it at that size; phase 4 (Study 8) adds a
# trainable copy of the encoder's /32 stages (tune_high) and a second dataset of 4500 scenes; phase 5
# (Study 9) continues phase 4's best with a longer, lower cosine on the same mixture; phase 6 (Study 14)
# continues phase 5's best on generator 1.1's labels with the rank term (rank_weight=0.6); phase 7 (Study
# 16) puts the rank term on Study 10's model, which also tunes the encoder's /16 stages (tune_mid); phase 8
# (Study 25b) trains a new one-block decoder alone under phase 7's frozen fusion; phase 9 (Study 27)
# fine-tunes all of it with phase 7's model as the teacher (--distill); phase 10 (Study 28) continues it
# with the teacher's term weighted twice; phase 11 (Study 29) continues that with the teacher teaching
# angles and widths only, the shipped model since 2026-12-24.
set -euo pipefail
cd "$(dirname "$0")/.."
G=${GRASPCLIP:-.venv/bin/graspclip}
PY=${PYTHON:-.venv/bin/python}
export MUJOCO_GL=${MUJOCO_GL:-egl}
# Every phase trained with torch's Adam, whose decay kept FAG switched off (docs/training.md, Study 22);
# `graspclip train` defaults to AdamW since, so the recipe names the optimizer it was made with.
COMMON=(--data data/main --split scene --batch-size 8 --val-data data/val --eval-every 500 --eval-samples 300
        --log-every 25 --checkpoint-every 250 --threads "${THREADS:-2}" --no-progress --optimizer adam)

# 1. Data: training (seed 0), validation for every choice (seed 1), a fresh seed read once for the report.
$G data generate --out data/main --scenes 1500 --seed 0 --workers 2 --no-progress
$G data generate --out data/val --scenes 200 --seed 1 --workers 2 --no-progress
$G data generate --out data/fresh --scenes 200 --seed 2026 --workers 2 --no-progress
$G data generate --out data/extra --scenes 4500 --seed 5 --workers 2 --no-progress  # more training scenes (phases 4-6)
$G data generate --out data/val2 --scenes 200 --seed 3 --workers 2 --no-progress  # phase 6's decision
$G data generate --out data/val4 --scenes 400 --seed 6 --workers 2 --no-progress  # phase 7's decision
$G data generate --out data/val13 --scenes 400 --seed 16 --workers 2 --no-progress  # phase 9's decision
$G data generate --out data/val15 --scenes 400 --seed 18 --workers 2 --no-progress  # phase 10's decision
$G data generate --out data/val17 --scenes 400 --seed 20 --workers 2 --no-progress  # phase 11's decision
# Phases 1 and 2 were trained on the labels of the generator before 2026-12-17's dense labels
# (commit 8a431a4 makes that data: ten labels per instance; docs/training.md, Study 4). Their runs
# record those datasets' content hashes, so on today's data a finished phase is kept as it is, and
# retraining one exactly means generating its data at that commit.
train_phase() {  # OUT, then the train options
  local out=$1; shift
  if [ -d "$out/final" ]; then echo "$out: finished (kept in git), not retrained"; return; fi
  $G train --out "$out" "${COMMON[@]}" "$@"  # a phase's own options override the common ones
}
# 2. Phase 1: continue v1 at its learning rate with smooth labels and the target head; stopped at
#    step 1524, where validation had been flat for 500 steps (docs/training.md).
train_phase training/phase1 --init training/v1 --steps 1524 --lr 3e-4 --seed 0 \
   --model-option angle_label_sigma=2 --model-option target_weight=1
# 3. Phase 2: cosine decay from 3e-4 to 0 over 4000 steps (a new sample order: seed 1), decoded as the
#    preset decodes today (jaw height of the labels, angle smoothing).
train_phase training/phase2 --init training/phase1/final --steps 4000 --lr 3e-4 --lr-schedule cosine \
   --schedule-steps 4000 --warmup-steps 100 --seed 1 --model-option decoding=preset
# 4. Phase 3 (Study 5): 320-px input, cosine 1e-4 -> 0 over 3000 steps, on the dense labels of
#    today's generator (so this phase retrains exactly from a fresh clone); validated on 600 samples.
train_phase training/study5-320 --init training/phase2/final --steps 3000 --lr 1e-4 --lr-schedule cosine \
   --schedule-steps 3000 --warmup-steps 100 --seed 2 --model-option input_size=320 --eval-samples 600 --threads 1
# 5. Phase 4 (Study 8): tune_high, three quarters of every epoch from data/extra, cosine 1e-4 -> 0 over
#    2000 steps; its best checkpoint (step 1000) is phase 5's init. Trained on MuJoCo 4.1.0 data, so on
#    other data a finished phase 4 is kept as it is (its final and best are in git).
train_phase training/study8-data-tune --init training/study5-320/best --steps 2000 --lr 1e-4 --lr-schedule cosine \
   --schedule-steps 2000 --warmup-steps 100 --seed 4 --model-option tune_high=true --mix-data data/extra \
   --mix-ratio 0.75 --eval-samples 600 --threads 1 --checkpoint-every 200 --log-every 10
# 6. Phase 5 (Study 9): from phase 4's best, cosine 5e-5 -> 0 over 3000 steps, a new sample order (MuJoCo
#    4.2.0 data).
train_phase training/study9-long --init training/study8-data-tune/best --steps 3000 --lr 5e-5 --lr-schedule cosine \
   --schedule-steps 3000 --warmup-steps 100 --seed 5 --model-option tune_high=true --mix-data data/extra \
   --mix-ratio 0.75 --eval-samples 600 --threads 1 --checkpoint-every 200 --log-every 10
# 7. Phase 6 (Study 14): from phase 5's best, generator 1.1's labels, the rank term at 0.6, cosine
#    5e-5 -> 0 over 1500 steps, seed 7, one thread.
train_phase training/study14-rank-dose --init training/study9-long/best --steps 1500 --lr 5e-5 --lr-schedule cosine \
   --schedule-steps 1500 --warmup-steps 100 --seed 7 --model-option tune_high=true --model-option rank_weight=0.6 \
   --mix-data data/extra --mix-ratio 0.75 --eval-samples 600 --threads 1 --checkpoint-every 100 --log-every 10
# 8. Phase 7 (Study 16): Study 10's best (tune_high and tune_mid, `training/study10-mid-lr/best`, kept in
#    git: that run trained on generator 1.0's data, which today's generator no longer makes) with phase
#    6's recipe: the rank term at 0.6, cosine 5e-5 -> 0 over 1500 steps, seed 7, two threads.
train_phase training/study16-rank-mid --init training/study10-mid-lr/best --steps 1500 --lr 5e-5 \
   --lr-schedule cosine --schedule-steps 1500 --warmup-steps 100 --seed 7 --model-option tune_high=true \
   --model-option tune_mid=true --model-option rank_weight=0.6 --mix-data data/extra --mix-ratio 0.75 \
   --eval-samples 600 --threads 2 --checkpoint-every 100 --log-every 10
# 9. Phase 8 (Study 25b): phase 7's best with a new one-block decoder (the 30 ms target), trained alone
#    under the frozen fusion and tuned stages: cosine 3e-4 -> 0 over 4000 steps, seed 25, one thread.
train_phase training/study25b-dec1-alone --init training/study16-rank-mid/best --reinit decoder \
   --freeze fusion high_stage mid_stage --model-option decoder_dims=[16] --model-option decoder_upsample=[1] \
   --mix-data data/extra --mix-ratio 0.75 --lr 3e-4 --lr-schedule cosine --schedule-steps 4000 --warmup-steps 100 \
   --steps 4000 --seed 25 --eval-every 1000 --log-every 50 --threads 1
# 10. Phase 9 (Study 27): phase 8's final, everything trained, phase 7's best as the teacher: cosine
#     5e-5 -> 0 over 4000 steps, seed 27, two threads.
train_phase training/study27-distill --init training/study25b-dec1-alone/final --distill training/study16-rank-mid/best \
   --mix-data data/extra --mix-ratio 0.75 --lr 5e-5 --lr-schedule cosine --schedule-steps 4000 --warmup-steps 100 \
   --steps 4000 --seed 27 --log-every 50
# 11. Phase 10 (Study 28): phase 9's final, the teacher's term weighted twice, cosine 5e-5 -> 0 over
#     3000 steps, seed 28, two threads.
train_phase training/study28-distill2 --init training/study27-distill/final --distill training/study16-rank-mid/best \
   --distill-weight 2 --mix-data data/extra --mix-ratio 0.75 --lr 5e-5 --lr-schedule cosine --schedule-steps 3000 \
   --warmup-steps 100 --steps 3000 --seed 28 --log-every 50
# 12. Phase 11 (Study 29): phase 10's best, the teacher for angles and widths only (its quality map
#     left to the labels and the rank term), cosine 5e-5 -> 0 over 2000 steps, seed 29, two threads.
train_phase training/study29-rect-only --init training/study28-distill2/best --distill training/study16-rank-mid/best \
   --distill-weight 2 --distill-quality-weight 0 --mix-data data/extra --mix-ratio 0.75 --lr 5e-5 --lr-schedule cosine \
   --schedule-steps 2000 --warmup-steps 100 --steps 2000 --seed 29 --log-every 50
# 13. Ship phase 11's best validation checkpoint (step 1500), decided on data/val17's scene train side:
#     paired +1.9 points [+0.7, +3.3] over phase 10's best, wrong objects -1.3 [-2.3, -0.3], rectangle
#     failures 3.3 % of the samples (docs/training.md, Study 29). Phases 9 and 10 were shipped before it,
#     on data/val13's and data/val15's decisions.
mkdir -p src/graspclip/assets/model
cp training/study29-rect-only/best/config.json training/study29-rect-only/best/model.safetensors src/graspclip/assets/model/
cp training/study29-rect-only/metrics.csv src/graspclip/assets/model/training_log.csv
# 14. The report, read once: the fresh seed's scene-split test side, training and held-out templates.
$G eval --model src/graspclip/assets/model --data data/fresh --split scene --limit 1000 --json \
   > src/graspclip/assets/model/eval_fresh_scene.json
$G eval --model src/graspclip/assets/model --data data/fresh --split scene --limit 1000 --templates heldout --json \
   > src/graspclip/assets/model/eval_fresh_scene_heldout.json
# 15. Its second look (docs/training.md, "A second look"): the crop classifier on data/main's objects,
#     the sentence map and the two weights on data/rerank's lists; first shipped on data/val8's decision
#     (paired +3.6 points [+2.4, +4.9], wrong objects -3.9), kept for this model on data/val18's (seed 21:
#     +3.1 [+1.9, +4.4], wrong objects -3.8).
$G data generate --out data/rerank --scenes 600 --seed 8 --workers 2 --no-progress
$G second-look --model src/graspclip/assets/model --objects-data data/main --lists-data data/rerank --top-k 3 --threads 2
# 16. Does it listen? The two probes on fresh scenes, and its speed.
$PY benchmarks/bench_language.py --cases 60
$PY benchmarks/bench_predict.py --threads 1 --model training/study16-rank-mid/best src/graspclip/assets/model  # beside the model before
