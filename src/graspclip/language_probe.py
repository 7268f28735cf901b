"""Does the language change the grasp? Probes on freshly generated (never trained on) scenes.

Two probes, each scored by what the top-1 grasp holds in the scene's part segmentation:

* **part**: one object, two tasks that need different parts of it (knife: cut -> handle,
  handover -> blade). A case counts when *both* grasps land on the part their task needs.
* **object**: two different objects, one instruction naming each. A case counts when each grasp
  lands on the object its instruction names.

Chance for the object probe with two objects is about 1/4 (each grasp on the named object with
probability ~1/2); the part probe's chance is lower still. ``look``: the model's second look
(``graspclip.models.second_look``), which then reranks each top-1 as ``predict --second-look`` does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grasp import Grasp
from .reranking import predict_with

PROBE_SEED_OFFSET = 1_000_000  # scene seeds far from any dataset's (data generate uses 0..N)
PART_PROBES = (  # (category, task, instruction) pairs whose required parts differ
    ("knife", (("cut", "Use the knife to cut the bread."), ("handover", "Hand the knife over to me."))),
    ("mug", (("drink", "Use the mug to drink some water."), ("handover", "Hand the mug over to me."))),
    ("spatula", (("flip", "Use the spatula to flip the pancake."), ("handover", "Hand the spatula over to me."))),
)
OBJECT_PAIRS = (("knife", "mug"), ("spoon", "hammer"), ("scissors", "pan"), ("fork", "bottle"))


@dataclass(frozen=True)
class ProbeResult:
    name: str
    hits: int
    n: int

    @property
    def rate(self) -> float:
        return self.hits / self.n if self.n else float("nan")


def _labels_at(scene, grasp: Grasp) -> tuple[int, str | None]:
    """(object index, part name) the grasp holds (``data.regions.held_by``, as the simulated robot's
    perception check reads it); (-1, None) on the table."""
    from .data.regions import held_by

    obj, part = held_by(grasp, scene.instance_seg, scene.part_seg)
    return (-1, None) if obj is None else (obj, scene.part_names[part] if part is not None else None)


def _instances(category: str) -> list[str]:
    from .objects import instances_of

    return [inst.instance_id for inst in instances_of(category)]


def part_probe(model, generator, cases: int, seed: int = 0, look=None) -> ProbeResult:
    from .ontology import load_ontology

    ont = load_ontology()
    rng = np.random.default_rng(seed)
    hits = n = 0
    for i in range(cases):
        category, tasks = PART_PROBES[i % len(PART_PROBES)]
        instance = str(rng.choice(_instances(category)))
        scene = generator.generate(PROBE_SEED_OFFSET + seed * 10_000 + i, [instance], clutter="light")
        if not scene.objects[0].upright:
            continue
        encoding = model.encode_image(scene.rgb)
        ok = True
        for task, text in tasks:
            obj, part = _labels_at(scene, predict_with(model, look, scene.rgb, text, encoding=encoding)[0])
            ok &= obj == 0 and part in ont.affordance(category, task)
        hits += ok
        n += 1
    return ProbeResult("part", hits, n)


def object_probe(model, generator, cases: int, seed: int = 0, look=None) -> ProbeResult:
    from .ontology import load_ontology

    ont = load_ontology()
    rng = np.random.default_rng(seed)
    hits = n = 0
    for i in range(cases):
        pair = OBJECT_PAIRS[i % len(OBJECT_PAIRS)]
        ids = [str(rng.choice(_instances(c))) for c in pair]
        scene = generator.generate(PROBE_SEED_OFFSET + seed * 10_000 + 5_000 + i, ids, clutter="light")
        encoding = model.encode_image(scene.rgb)
        ok = True
        for index, category in enumerate(pair):
            task = ont.tasks_for(category)[0]
            _, text = ont.sample_instruction(rng, task, category=category)
            obj, _ = _labels_at(scene, predict_with(model, look, scene.rgb, text, encoding=encoding)[0])
            ok &= obj == index
        hits += ok
        n += 1
    return ProbeResult("object", hits, n)
