"""The language matters: the shipped model's grasp follows the instruction on freshly generated
scenes it never saw (graspclip.language_probe; benchmarks/bench_language.py runs more cases).

* part probe: one object, two tasks that need different parts (knife: cut -> handle, handover ->
  blade; mug; spatula); a case counts when both grasps land on their task's part.
* object probe: two objects, an instruction naming each; a case counts when both grasps land on
  the named object. A model that ignores the words puts both grasps on the same spot, so it can
  never pass a case of either probe; placing them at random passes about 1 in 4 object cases.
"""

import os

import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "egl")

from graspclip.language_probe import object_probe, part_probe  # noqa: E402
from graspclip.models.graspclip import GraspCLIP  # noqa: E402

pytestmark = pytest.mark.slow  # the shipped model on freshly rendered scenes, ~9 s

CASES = 12  # per probe: a few seconds of rendering and prediction
SEED = 0
# Well above what a language-blind model can reach (0) and, for objects, above chance (~1/4).
MIN_PART_RATE = 0.25
MIN_OBJECT_RATE = 0.5


@pytest.fixture(scope="module")
def probes():
    from graspclip.models.second_look import SecondLook
    from graspclip.scenes import SceneConfig, SceneGenerator

    torch.set_num_threads(1)
    model = GraspCLIP.from_pretrained()
    look = SecondLook.from_pretrained()
    gen = SceneGenerator(SceneConfig(image_size=320))
    try:
        yield {"part": part_probe(model, gen, CASES, seed=SEED), "object": object_probe(model, gen, CASES, seed=SEED),
               "object_look": object_probe(model, gen, CASES, seed=SEED, look=look)}
    finally:
        gen.close()


def test_different_tasks_put_the_grasp_on_different_parts(probes):
    r = probes["part"]
    assert r.n >= CASES // 2 and r.rate >= MIN_PART_RATE, f"part probe {r.hits}/{r.n}"


def test_different_object_names_put_the_grasp_on_different_objects(probes):
    r = probes["object"]
    assert r.n == CASES and r.rate >= MIN_OBJECT_RATE, f"object probe {r.hits}/{r.n}"


def test_with_its_second_look_the_grasp_still_follows_the_named_object(probes):
    r = probes["object_look"]
    assert r.n == CASES and r.rate >= MIN_OBJECT_RATE, f"object probe with the second look {r.hits}/{r.n}"
