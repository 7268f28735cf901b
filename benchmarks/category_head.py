"""How well a model's category head (``category_weight``) names the objects of new scenes.

    .venv/bin/python benchmarks/category_head.py --model training/study18-category/best --data data/val \
        --scenes 200 --threads 2

One sample per scene (the head does not read the words; any instruction will do). Each visible
object's instance mask is area-averaged to the head's grid (/32 on v_high, /16 on mid, /8 on v_cog), the head's
logits are averaged under it, and their argmax is the object's predicted category. Prints the accuracy
over objects, per category, and the commonest confusions, to tell whether the map the language reads
there can tell look-alike tools apart (compare the frozen features' linear probe, ``benchmarks/probe_features.py``).
"""

from __future__ import annotations

import argparse
from collections import Counter


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="scene")
    p.add_argument("--side", default="test")
    p.add_argument("--scenes", type=int, default=200)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--pairs", type=int, default=12)
    args = p.parse_args(argv)

    import torch
    import torch.nn.functional as F

    from graspclip.data.dataset import GraspDataset
    from graspclip.errors import GraspclipError
    from graspclip.evaluate import EVAL_SEED, evenly_spaced
    from graspclip.models import GraspCLIP
    from graspclip.models.fusion import CATEGORY_HEAD

    torch.set_num_threads(args.threads)
    model = GraspCLIP.from_pretrained(args.model).eval()
    if getattr(model.fusion, "category_head", None) is None:
        raise GraspclipError(f"{args.model} has no category head (it was not trained with category_weight > 0)")
    ds = GraspDataset(args.data, args.split, side=args.side, image_size=model.config.input_size, seed=EVAL_SEED,
                      fit="letterbox", with_masks=True)
    first = {}
    for i, s in enumerate(ds.items):
        first.setdefault(s["scene"], i)
    per_scene = list(first.values())
    chosen = [per_scene[k] for k in evenly_spaced(len(per_scene), args.scenes)]
    names = list(ds.reader.ontology.categories)
    hits, seen, confusions = Counter(), Counter(), Counter()
    with torch.inference_mode():
        for i in chosen:
            item = ds[i]
            images = item["image"][None]
            visual = model.encode_visual_for_fusion(images)
            logits = model.fusion(visual, model.encode_text([item["instruction"]]))[CATEGORY_HEAD][0]  # (C, h, w)
            inst = item["instance"]
            for k, obj in enumerate(ds.reader.annotations[item["meta"]["scene"]]["objects"]):
                share = F.adaptive_avg_pool2d((inst == k).float()[None, None], logits.shape[-2:])[0, 0]
                if share.sum() <= 0:
                    continue
                guess = names[int((logits * share).sum(dim=(1, 2)).argmax())]
                seen[obj["category"]] += 1
                hits[obj["category"]] += guess == obj["category"]
                if guess != obj["category"]:
                    confusions[(obj["category"], guess)] += 1
    total = sum(seen.values())
    print(f"{args.model} on {args.data} ({args.split} {args.side}, {len(chosen)}"
          f" scenes): {sum(hits.values())}/{total} objects named right ({100 * sum(hits.values()) / max(total, 1):.1f} %)")
    print("per category: " + ", ".join(f"{c} {hits[c]}/{seen[c]}" for c in sorted(seen, key=lambda c: hits[c] / seen[c])))
    print("commonest confusions (true -> named): " + ", ".join(
        f"{a} -> {b} {v}" for (a, b), v in confusions.most_common(args.pairs)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
