"""Decoding choices on one trained model, side by side on the same predicted maps (no retraining).

    .venv/bin/python benchmarks/bench_decode.py --model src/graspclip/assets/model --data data/val \
        --limit 600 --angle-sigma 0 1 2 4 8 --jaw-height 14 7.7

The network runs once per sample; every combination of ``--angle-sigma`` (circular smoothing of
the peak's angle probabilities, in bins: GraspMapCodec.angle_sigma) and ``--jaw-height`` (the
predicted rectangle's jaw size, model input pixels) decodes the same maps. Prints top-1 success
with its interval and the failure modes (graspclip.failures) per variant; ``--json`` writes them.
Choose decoding on a validation dataset (another seed), never on the test side you report.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from dataclasses import replace

os.environ.setdefault("MUJOCO_GL", "egl")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", default=None, help="model directory (default: the shipped model)")
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="scene")
    p.add_argument("--side", default="test")
    p.add_argument("--limit", type=int, default=600, help="evenly spaced samples")
    p.add_argument("--angle-sigma", type=float, nargs="+", default=[0.0])
    p.add_argument("--jaw-height", type=float, nargs="+", default=None, help="default: the model's")
    p.add_argument("--quality-sigma", type=float, nargs="+", default=None,
                   help="Gaussian smoothing of the quality map before the peaks, map pixels (default: the model's)")
    p.add_argument("--target-gate", type=float, nargs="+", default=[0.0],
                   help="models with a target head: quality x target probability ** this before the peaks")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", default=None, help="write the results here")
    args = p.parse_args(argv)

    import torch
    from torch.utils.data import DataLoader, Subset

    from graspclip.data.dataset import GraspDataset, collate_grasp_batch, has_masks
    from graspclip.evaluate import EVAL_SEED, evenly_spaced, input_encodings
    from graspclip.failures import FailureModes, classify
    from graspclip.grasp import Grasp
    from graspclip.metrics import grasp_success, success_rate
    from graspclip.models import GraspCLIP
    from graspclip.ontology import load_ontology

    torch.set_num_threads(args.threads)
    model = GraspCLIP.from_pretrained(args.model)
    size = model.config.input_size
    ds = GraspDataset(args.data, args.split, side=args.side, image_size=size, seed=EVAL_SEED, fit="letterbox",
                      with_masks=has_masks(args.data, args.split, args.side))
    loader = DataLoader(Subset(ds, evenly_spaced(len(ds), args.limit)), batch_size=8, collate_fn=collate_grasp_batch)
    heights = args.jaw_height or [model.codec.jaw_height]
    qsigmas = args.quality_sigma or [model.codec.quality_sigma]
    variants = list(itertools.product(args.angle_sigma, heights, args.target_gate, qsigmas))
    codecs = [replace(model.codec, angle_sigma=s, jaw_height=h, quality_sigma=q) for s, h, _, q in variants]
    ont = load_ontology()
    ok = {v: [] for v in variants}
    modes = {v: [] for v in variants}
    t0 = time.perf_counter()
    for batch in loader:
        encodings = input_encodings(model, batch["image"], letterboxes=batch.get("letterbox"))
        results = model.predict_batch(encodings, batch["instruction"], top_k=1, return_maps=True)
        for i, (_, maps) in enumerate(results):
            gts = [Grasp.from_array(r) for r in batch["grasps"][i].tolist()]
            masks = (batch["instance"][i].numpy(), batch["part"][i].numpy()) if "instance" in batch else (None, None)
            for v, codec in zip(variants, codecs):
                quality = maps["quality"] * maps["target"] ** v[2] if v[2] and "target" in maps else maps["quality"]
                found = codec.decode(quality, maps["angle"], maps["width"], (size, size), 1, angle_logits=False)
                first = found[0] if found else None
                hit = first is not None and grasp_success(first, gts)
                ok[v].append(hit)
                modes[v].append(classify(first, gts, hit, batch["meta"][i], *masks, ontology=ont))
    out = []
    for v in variants:
        rate, f = success_rate(ok[v]), FailureModes.collect(modes[v], [])
        out.append({"angle_sigma": v[0], "jaw_height": v[1], "target_gate": v[2], "quality_sigma": v[3],
                    "success": rate.rate, "ci_low": rate.ci_low,
                    "ci_high": rate.ci_high, "n": rate.n, "shares": f.to_dict()["shares"]})
        print(f"angle_sigma {v[0]:>4g}  jaw {v[1]:>5.2f} px  gate {v[2]:g}  quality_sigma {v[3]:g}: top-1 {rate}  " +
              "  ".join(f"{m} {100 * f.share(m):.1f}" for m in ("wrong_object", "off_object", "wrong_part",
                                                                "rectangle_angle", "rectangle_offset")))
    print(f"{len(ok[variants[0]])} samples of {args.data} ({args.split} {args.side}), model "
          f"{args.model or 'shipped'}, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"model": args.model or "shipped", "data": args.data, "split": args.split, "side": args.side,
                       "limit": args.limit, "variants": out}, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
