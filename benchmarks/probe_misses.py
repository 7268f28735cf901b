"""Why the object probe's misses were misses: each of its grasps read at the pixel under the centre (the
probes' rule before 2026-12-24) and by ``data.regions.held_by``, beside the metric against the named
object's ground truth, and how many of that object's ground-truth centres lie on it.

    MUJOCO_GL=egl .venv/bin/python benchmarks/probe_misses.py --cases 60 [--seed 0]

It replays ``graspclip.language_probe.object_probe``'s scenes and instructions (the same seeds and draws).
"""

from __future__ import annotations

import argparse
import math
import os
from collections import Counter

os.environ.setdefault("MUJOCO_GL", "egl")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default=None, help="model directory (default: the shipped model)")
    p.add_argument("--cases", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()

    import numpy as np
    import torch

    from graspclip import language_probe as lp
    from graspclip.data.regions import held_by
    from graspclip.metrics import grasp_success
    from graspclip.models.graspclip import GraspCLIP
    from graspclip.ontology import load_ontology
    from graspclip.scenes import SceneConfig, SceneGenerator

    torch.set_num_threads(1)
    model, ont = GraspCLIP.from_pretrained(a.model), load_ontology()
    gen = SceneGenerator(SceneConfig(image_size=320))
    rng = np.random.default_rng(a.seed)  # the draws object_probe makes, in its order
    misses, rows = Counter(), Counter()
    for i in range(a.cases):
        pair = lp.OBJECT_PAIRS[i % len(lp.OBJECT_PAIRS)]
        ids = [str(rng.choice(lp._instances(c))) for c in pair]
        scene = gen.generate(lp.PROBE_SEED_OFFSET + a.seed * 10_000 + 5_000 + i, ids, clutter="light")
        encoding = model.encode_image(scene.rgb)
        case_old = case_new = True
        for index, category in enumerate(pair):
            task = ont.tasks_for(category)[0]
            _, text = ont.sample_instruction(rng, task, category=category)
            g = model.predict(encoding, text)[0]
            h, w = scene.instance_seg.shape
            centre = int(scene.instance_seg[min(max(int(math.floor(g.y)), 0), h - 1),
                                            min(max(int(math.floor(g.x)), 0), w - 1)])
            held = held_by(g, scene.instance_seg, scene.part_seg)[0]
            parts = ont.affordance(category, task)
            gts = [pg.grasp for pg in scene.objects[index].grasps if pg.part in parts and pg.visible and pg.collision_free]
            on_mask = [scene.instance_seg[min(int(t.y), h - 1), min(int(t.x), w - 1)] == index for t in gts]
            case_old &= centre == index
            case_new &= held == index
            if centre != index:
                misses[(category, "table" if centre < 0 else "another object")] += 1
            rows[category, "grasps"] += 1
            rows[category, "pass the metric"] += bool(gts) and grasp_success(g, gts)
            rows[category, "ground-truth centres"] += len(gts)
            rows[category, "ground-truth centres on the object"] += int(sum(on_mask))
        rows["cases", "hit (centre pixel)"] += case_old
        rows["cases", "hit (held_by)"] += case_new
    gen.close()
    print(f"object probe, {a.cases} cases of seed {a.seed}, model {a.model or 'shipped'}")
    for (key, what), n in sorted(rows.items()):
        print(f"  {key:10s} {what:36s} {n}")
    print("  grasps the centre rule counted as misses (named object, where its centre fell):")
    for (category, where), n in misses.most_common():
        print(f"    {category:10s} {where:16s} {n}")


if __name__ == "__main__":
    main()
