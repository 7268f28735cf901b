"""Failure modes under the two rules for what a grasp holds: the pixel under its centre (before
2026-12-24) and ``graspclip.data.regions.held_by`` (the object covering most of the grasp's centre
region, or where that is table of its whole opening, as the simulated robot reads it), on the same
samples and predictions.

    MUJOCO_GL=egl .venv/bin/python benchmarks/failure_rule.py --data data/val8 --side train --limit 1000 [--second-look]
"""

from __future__ import annotations

import argparse
import json
import math


def held_at_centre(grasp, instance, part) -> tuple[int | None, int | None]:
    """The old rule: the object and part under the centre pixel."""
    h, w = instance.shape
    r, c = min(max(int(math.floor(grasp.y)), 0), h - 1), min(max(int(math.floor(grasp.x)), 0), w - 1)
    if instance[r, c] < 0:
        return None, None
    return int(instance[r, c]), (int(part[r, c]) if part[r, c] >= 0 else None)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default=None, help="model directory (default: the shipped model)")
    p.add_argument("--data", required=True)
    p.add_argument("--side", default="train")
    p.add_argument("--limit", type=int, default=1000)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--second-look", action="store_true", help="the model with its second look")
    a = p.parse_args()

    import torch

    import graspclip.failures as failures
    from graspclip.evaluate import evaluate
    from graspclip.models.graspclip import GraspCLIP

    torch.set_num_threads(a.threads)
    model = GraspCLIP.from_pretrained(a.model)
    if a.second_look:
        from graspclip.evaluate import WithSecondLook
        from graspclip.models.second_look import SecondLook

        model = WithSecondLook(model, SecondLook.from_pretrained(a.model))
    shares = {"held_by": evaluate(model, a.data, side=a.side, max_samples=a.limit).failures}
    failures.held_by = held_at_centre  # the old rule, on the same (deterministic) predictions
    shares["centre pixel"] = evaluate(model, a.data, side=a.side, max_samples=a.limit).failures
    print(json.dumps({rule: f.to_dict()["shares"] for rule, f in shares.items()}, indent=2))


if __name__ == "__main__":
    main()
