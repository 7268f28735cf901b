#!/usr/bin/env bash
# Reproduce the shipped model (src/graspclip/assets/model): the exact commands that made it.
# Runs on CPU; on the 2-core development machine it takes about 90 minutes (with a warm feature cache).
set -euo pipefail
cd "$(dirname "$0")/.."
G=${GRASPCLIP:-.venv/bin/graspclip}
DATA=${DATA:-data/main}
RUN=${RUN:-runs/shipped}
STEPS=${STEPS:-8000}
export MUJOCO_GL=${MUJOCO_GL:-egl}

# 1. The dataset: 1500 scenes at 320 px, seed 0 (resumes if interrupted).
$G data generate --out "$DATA" --scenes 1500 --seed 0 --workers 2 --no-progress
# 2. Train on the scene split's training side (the cpu preset, offline encoders, frozen).
#    lr 3e-4 rather than the paper's 1e-4: the paper trains 500 epochs; we train ~2.1 epochs.
#    (The shipped run was made with --out runs/shipped2 and --no-progress; neither changes the weights.)
$G train --data "$DATA" --split scene --preset cpu --encoder offline --out "$RUN" \
   --steps "$STEPS" --batch-size 8 --lr 3e-4 --seed 0 --no-eval --log-every 25 \
   --checkpoint-every 250 --threads 1
# 3. Ship the final weights (not a checkpoint picked on the test set).
mkdir -p src/graspclip/assets/model
cp "$RUN"/final/config.json "$RUN"/final/model.safetensors src/graspclip/assets/model/
cp "$RUN"/metrics.csv src/graspclip/assets/model/training_log.csv
# 4. Evaluate on the scene split's test side (seen and held-out templates).
$G eval --model src/graspclip/assets/model --data "$DATA" --split scene --limit 1000 --json \
   > src/graspclip/assets/model/eval_scene.json
$G eval --model src/graspclip/assets/model --data "$DATA" --split scene --limit 1000 --templates heldout --json \
   > src/graspclip/assets/model/eval_scene_heldout.json
# 5. Does it listen? Own vs another instruction of the same scene, and the two probes on fresh scenes.
.venv/bin/python benchmarks/bench_language_gain.py --data "$DATA" --samples 400
.venv/bin/python benchmarks/bench_language.py --cases 60
