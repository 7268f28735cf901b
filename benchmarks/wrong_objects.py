"""Who the wrong objects are: a model's wrong-object picks read per sample, and a dataset's ambiguous labels.

    MUJOCO_GL=egl .venv/bin/python benchmarks/wrong_objects.py --model src/graspclip/assets/model \
        --data data/v10-val --side train --limit 1000 --threads 2

Per wrong-object pick (``graspclip.failures``): is the picked object of a target's category (a label
that names one of two forks), of a category that affords the task, or neither; and at which rank of the
top 5 the first successful grasp is; and the commonest (target category, picked category) pairs, to tell
objects that look alike from tasks read wrong. Also counts the dataset's object samples whose category has another
object in the scene with valid grasps for the same task (generator 1.0's ambiguous labels).
"""

from __future__ import annotations

import argparse
import os
from collections import Counter

os.environ.setdefault("MUJOCO_GL", "egl")
TOP_K = 5


def ambiguous_object_samples(reader) -> tuple[int, int]:
    """(object samples, those whose category has another valid object for the task in the scene)."""
    valid: dict = {}
    for s in reader.samples:
        if s["kind"] == "object":
            for o in s["objects"]:
                valid.setdefault((s["scene"], s["task"]), set()).add(o)
    n = amb = 0
    for s in reader.samples:
        if s["kind"] != "object":
            continue
        cats = [o["category"] for o in reader.annotations[s["scene"]]["objects"]]
        c = cats[s["objects"][0]]
        n += 1
        amb += len([o for o in valid[(s["scene"], s["task"])] if cats[o] == c]) > len(s["objects"])
    return n, amb


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", default=None)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="scene")
    p.add_argument("--side", default="train")
    p.add_argument("--limit", type=int, default=1000)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--pairs", type=int, default=15, help="how many of the commonest category pairs to list")
    args = p.parse_args(argv)

    import torch
    from torch.utils.data import DataLoader, Subset

    from graspclip.data.dataset import GraspDataset, collate_grasp_batch
    from graspclip.evaluate import EVAL_SEED, evenly_spaced, input_encodings
    from graspclip.failures import classify
    from graspclip.grasp import Grasp
    from graspclip.metrics import grasp_success
    from graspclip.models import GraspCLIP
    from graspclip.ontology import load_ontology

    torch.set_num_threads(args.threads)
    model = GraspCLIP.from_pretrained(args.model).eval()
    ds = GraspDataset(args.data, args.split, side=args.side, image_size=model.config.input_size, seed=EVAL_SEED,
                      fit="letterbox", with_masks=True)
    n_obj, n_amb = ambiguous_object_samples(ds.reader)
    print(f"{args.data}: {n_amb} of {n_obj} object samples name a category with another valid object for the task")
    loader = DataLoader(Subset(ds, evenly_spaced(len(ds), args.limit)), batch_size=8, collate_fn=collate_grasp_batch)
    onto, modes, causes, ranks, pairs = load_ontology(), Counter(), Counter(), Counter(), Counter()
    with torch.inference_mode():
        for batch in loader:
            encs = input_encodings(model, batch["image"], None, batch.get("letterbox"))
            for i, ranked in enumerate(model.predict_batch(encs, list(batch["instruction"]), top_k=TOP_K)):
                gts = [Grasp.from_array(r) for r in batch["grasps"][i].tolist()]
                meta, inst = batch["meta"][i], batch["instance"][i].numpy()
                ok = bool(ranked) and grasp_success(ranked[0], gts)
                mode = classify(ranked[0] if ranked else None, gts, ok, meta, inst, batch["part"][i].numpy(),
                                ontology=onto)
                modes[mode] += 1
                if mode != "wrong_object":
                    continue
                g = ranked[0]
                r = min(max(int(g.y), 0), inst.shape[0] - 1)
                c = min(max(int(g.x), 0), inst.shape[1] - 1)
                picked = ds.reader.annotations[meta["scene"]]["objects"][int(inst[r, c])]["category"]
                cause = ("same category as a target" if picked in {t["category"] for t in meta["targets"]} else
                         "affords the task" if onto.affordance_table[picked].get(meta["task"]) else "does not afford it")
                causes[(meta["kind"], cause)] += 1
                wanted = "/".join(sorted({t["category"] for t in meta["targets"]}))
                pairs[(wanted, picked, meta["task"], meta["kind"], cause)] += 1
                ranks[next((k + 1 for k, h in enumerate(ranked) if grasp_success(h, gts)), None)] += 1
    print(f"{sum(modes.values())} samples: " + ", ".join(f"{m} {v}" for m, v in modes.most_common()))
    for (kind, cause), v in sorted(causes.items()):
        print(f"  wrong object, {kind} instruction, picked object {cause}: {v}")
    print("  rank of the first successful grasp among the top 5 (None: none): "
          + ", ".join(f"{k}: {v}" for k, v in sorted(ranks.items(), key=lambda kv: (kv[0] is None, kv[0] or 0))))
    print("  commonest wrong picks (target categories -> picked category, task, instruction kind, cause):")
    for (wanted, picked, task, kind, cause), v in pairs.most_common(args.pairs):
        print(f"    {v:3d}  {wanted} -> {picked}  ({task}, {kind}, {cause})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
