"""Regenerate the web page's bundled example scenes (``static/examples/``).

    python -m graspclip.serve.make_examples

Renders a few fixed scenes with :mod:`graspclip.scenes` at the dataset's 320 px, writes each
as a small PNG, and writes ``examples.json`` with a few instructions per scene taken from the
scene's own task annotations (so every instruction names a task some visible object affords).
Run it only when the scene code changes; the PNGs are committed.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

IMAGE_SIZE = 320  # the dataset's scene size
INSTRUCTIONS_PER_SCENE = 4
MANIFEST = "examples.json"
OUT_DIR = Path(__file__).parent / "static" / "examples"
# (file stem, shown name, seed, instances, clutter): fixed so the examples do not drift.
SCENES = (
    ("kitchen", "Knife, mug and spoon", 11, ("knife_00", "mug_01", "spoon_00"), "light"),
    ("workshop", "Hammer, scissors and screwdriver", 12, ("hammer_00", "scissors_00", "screwdriver_00"), "light"),
    ("sink", "Cup, toothbrush and scrub brush", 13, ("cup_00", "toothbrush_00", "scrub_brush_00"), "light"),
    ("cooking", "Pan, spatula, ladle, whisk and fork", 14,
     ("pan_00", "spatula_00", "ladle_00", "whisk_00", "fork_00"), "heavy"),
)


def instructions_for(scene, ontology, rng: np.random.Generator) -> list[str]:
    """Distinct instructions for tasks the scene's objects afford (object-naming templates)."""
    from graspclip.scenes import task_annotations

    texts: list[str] = []
    for ann in task_annotations(scene, ontology):
        if not ann.grasps:
            continue
        _, text = ontology.sample_instruction(rng, ann.task, ann.category)
        if text not in texts:
            texts.append(text)
    rng.shuffle(texts)
    return texts[:INSTRUCTIONS_PER_SCENE]


def main() -> None:
    from PIL import Image

    from graspclip.ontology import load_ontology
    from graspclip.scenes import SceneConfig, SceneGenerator

    ontology = load_ontology()
    gen = SceneGenerator(SceneConfig(image_size=IMAGE_SIZE), ontology=ontology)
    manifest = []
    for stem, name, seed, instances, clutter in SCENES:
        scene = gen.generate(seed, list(instances), clutter=clutter)
        Image.fromarray(scene.rgb).save(OUT_DIR / f"{stem}.png", optimize=True)
        manifest.append({"id": stem, "name": name, "file": f"{stem}.png",
                         "instructions": instructions_for(scene, ontology, np.random.default_rng(seed))})
        print(f"{stem}: {manifest[-1]['instructions']}")
    gen.close()
    (OUT_DIR / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
