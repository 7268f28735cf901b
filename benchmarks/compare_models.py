"""Two or more trained models on the same samples, with a paired scene-resampling interval.

    .venv/bin/python benchmarks/compare_models.py --model training/phase2/final training/study5-320/best \
        --data data/val --limit 600

Every model predicts the same evenly spaced samples (each at its own input size). Printed per model:
top-1 success and the failure modes; then, for every model after the first, the difference from the
first in success and in wrong-object share with a 95 % interval from resampling whole scenes with
replacement (samples of one scene are not independent, so a per-sample interval is optimistic), the
same resampled scenes for both models. Choose on a validation dataset, never on the test side you report.
``DIR+look`` is the model in DIR with its second look (``graspclip second-look``) reranking its top candidates.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

RESAMPLES = 2000  # scene bootstrap draws
CONFIDENCE = 0.95
LOOK_SUFFIX = "+look"


def outcomes(model, data: str, split: str, side: str, limit: int) -> list[dict]:
    """Per sample: sample id, scene id, top-1 success and failure mode."""
    from torch.utils.data import DataLoader, Subset

    from graspclip.data.dataset import GraspDataset, collate_grasp_batch, has_masks
    from graspclip.evaluate import EVAL_SEED, evenly_spaced, predict_samples
    from graspclip.failures import classify
    from graspclip.grasp import Grasp
    from graspclip.metrics import grasp_success
    from graspclip.ontology import load_ontology

    ds = GraspDataset(data, split, side=side, image_size=model.config.input_size, seed=EVAL_SEED, fit="letterbox",
                      with_masks=has_masks(data, split, side))
    loader = DataLoader(Subset(ds, evenly_spaced(len(ds), limit)), batch_size=8, collate_fn=collate_grasp_batch)
    ontology, rows = load_ontology(), []
    for batch in loader:
        for i, ranked in enumerate(predict_samples(model, batch, top_k=1)):
            gts = [Grasp.from_array(r) for r in batch["grasps"][i].tolist()]
            first = ranked[0] if ranked else None
            ok = first is not None and grasp_success(first, gts)
            masks = (batch["instance"][i].numpy(), batch["part"][i].numpy()) if "instance" in batch else (None, None)
            meta = batch["meta"][i]
            rows.append({"sample": meta["sample_id"], "scene": meta["scene_id"], "success": bool(ok),
                         "mode": classify(first, gts, ok, meta, *masks, ontology=ontology)})
    return rows


def paired_scene_interval(first: list[dict], other: list[dict], key, seed: int = 0) -> tuple[float, float, float]:
    """Difference other - first in the mean of ``key(row)``, and its scene-resampled interval."""
    scenes = sorted({r["scene"] for r in first})
    index = {s: j for j, s in enumerate(scenes)}
    sums = np.zeros((len(scenes), 2))
    counts = np.zeros(len(scenes))
    for a, b in zip(first, other):
        j = index[a["scene"]]
        sums[j] += (key(a), key(b))
        counts[j] += 1
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(scenes), (RESAMPLES, len(scenes)))
    n = counts[draws].sum(axis=1)
    diff = (sums[draws, 1].sum(axis=1) - sums[draws, 0].sum(axis=1)) / n
    tail = 100 * (1 - CONFIDENCE) / 2
    point = (sums[:, 1].sum() - sums[:, 0].sum()) / counts.sum()
    return float(point), float(np.percentile(diff, tail)), float(np.percentile(diff, 100 - tail))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", nargs="+", required=True,
                   help="model directories (DIR+look: with its second look); the first is the reference")
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="scene")
    p.add_argument("--side", default="test")
    p.add_argument("--limit", type=int, default=600, help="evenly spaced samples")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", default=None, help="write the per-sample outcomes and the comparison here")
    args = p.parse_args(argv)

    import torch

    from graspclip.metrics import success_rate
    from graspclip.models import GraspCLIP

    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    results = {}
    for path in args.model:
        directory = path.removesuffix(LOOK_SUFFIX)
        model = GraspCLIP.from_pretrained(directory).eval()
        if path.endswith(LOOK_SUFFIX):
            from graspclip.evaluate import WithSecondLook
            from graspclip.models.second_look import SecondLook

            model = WithSecondLook(model, SecondLook.from_pretrained(directory)).eval()
        results[path] = outcomes(model, args.data, args.split, args.side, args.limit)
    first_path, first = args.model[0], results[args.model[0]]
    report = {"data": args.data, "split": args.split, "side": args.side, "limit": args.limit, "models": {}}
    for path, rows in results.items():
        if [r["sample"] for r in rows] != [r["sample"] for r in first]:
            raise SystemExit(f"{path} saw other samples than {first_path}")
        modes = [r["mode"] for r in rows]
        shares = {m: modes.count(m) / len(modes) for m in sorted(set(modes))}
        entry = {"success": str(success_rate([r["success"] for r in rows])), "shares": shares}
        line = f"{path}: top-1 {entry['success']}  " + "  ".join(f"{m} {100 * v:.1f}" for m, v in shares.items())
        if path != first_path:
            d = paired_scene_interval(first, rows, lambda r: float(r["success"]))
            w = paired_scene_interval(first, rows, lambda r: float(r["mode"] == "wrong_object"))
            entry["vs_first"] = {"success": d, "wrong_object": w}
            line += (f"\n    minus {first_path}: success {100 * d[0]:+.1f} [{100 * d[1]:+.1f}, {100 * d[2]:+.1f}], "
                     f"wrong object {100 * w[0]:+.1f} [{100 * w[1]:+.1f}, {100 * w[2]:+.1f}] points "
                     f"({RESAMPLES} scene resamples)")
        report["models"][path] = entry
        print(line)
    scenes = len({r["scene"] for r in first})
    print(f"{len(first)} samples from {scenes} scenes of {args.data} ({args.split} {args.side}), "
          f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)
    if args.json:
        report["outcomes"] = results
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(report, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
