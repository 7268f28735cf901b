"""Does the model use the instruction? Top-1 success with each test sample's own instruction vs
with another instruction of the same scene (rotated among the scene's samples), on a dataset split.

A model that ignores the language scores the same on both; the gap is what the words are worth.

    .venv/bin/python benchmarks/bench_language_gain.py --data data/main [--model DIR] [--split scene]
        [--samples 200] [--checkpoint RUN]   # RUN: a training run's latest checkpoint instead of a model
"""

import argparse
import os
import platform
from collections import defaultdict
from pathlib import Path

SAMPLES_PER_SCENE = 4  # test samples taken from each chosen scene (their instructions are rotated)
BATCH = 8


def load(args):
    from graspclip.models.graspclip import GraspCLIP

    if not args.checkpoint:
        return GraspCLIP.from_pretrained(args.model)
    # A run in progress: its config.json is the TrainConfig, the weights are the checkpoint's.
    import json

    from safetensors.torch import load_file

    from graspclip.models.config import ModelConfig
    from graspclip.models.runtime import flush_denormals

    run = Path(args.checkpoint)
    saved = json.loads((run / "config.json").read_text())
    model = GraspCLIP(ModelConfig.from_preset(saved.get("preset") or "cpu", **dict(args.option)))
    model.load_state_dict(load_file(str(run / "checkpoint" / "model.safetensors")), strict=False)
    flush_denormals()
    return model.eval()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True)
    parser.add_argument("--model", default=None, help="model directory (default: the shipped model)")
    parser.add_argument("--checkpoint", default=None, help="a training run directory (its latest checkpoint)")
    parser.add_argument("--option", nargs=2, action="append", default=[], metavar=("KEY", "JSON"),
                        help="model config override for --checkpoint runs trained with non-preset settings")
    parser.add_argument("--split", default="scene")
    parser.add_argument("--samples", type=int, default=200)
    args = parser.parse_args()
    args.option = [(k, __import__("json").loads(v)) for k, v in args.option]

    import torch

    from graspclip.data.dataset import GraspDataset, collate_grasp_batch
    from graspclip.evaluate import EVAL_SEED, evenly_spaced, predict_samples
    from graspclip.grasp import Grasp
    from graspclip.metrics import grasp_success, success_rate

    torch.set_num_threads(1)
    model = load(args)
    ds = GraspDataset(args.data, args.split, side="test", image_size=model.config.input_size, codec=model.codec,
                      seed=EVAL_SEED)
    by_scene = defaultdict(list)
    for i, item in enumerate(ds.items):
        by_scene[item["scene"]].append(i)
    scenes = sorted(s for s, ids in by_scene.items() if len(ids) > 1)  # rotation needs two samples
    picked = []
    for k in evenly_spaced(len(scenes), max(1, args.samples // SAMPLES_PER_SCENE)):
        ids = by_scene[scenes[k]]
        picked.append([ids[j] for j in evenly_spaced(len(ids), SAMPLES_PER_SCENE)])
    items = [ds[i] for group in picked for i in group]
    own = [it["instruction"] for it in items]
    rotated, start = [], 0
    for group in picked:  # sample j gets the instruction of sample j + 1 of its scene
        n = len(group)
        rotated += [own[start + (j + 1) % n] for j in range(n)]
        start += n

    def score(instructions):
        hits = []
        for s in range(0, len(items), BATCH):
            chunk = items[s:s + BATCH]
            batch = collate_grasp_batch(chunk)
            batch["instruction"] = instructions[s:s + BATCH]
            for pred, item in zip(predict_samples(model, batch, 1), chunk):
                hits.append(grasp_success(pred[0], [Grasp.from_array(g) for g in item["grasps"].tolist()]))
        return success_rate(hits)

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"model: {args.checkpoint or args.model or 'shipped'}; {args.data} {args.split} test, "
          f"{len(items)} samples from {len(picked)} scenes")
    print(f"own instruction:          {score(own)}")
    print(f"another of the same scene: {score(rotated)}")


if __name__ == "__main__":
    main()
