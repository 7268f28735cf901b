"""Grasp predictors for simulated trials: any callable ``Observation -> list[Grasp]`` (best first).

``OraclePredictor`` answers with the scene's ground truth (a valid annotated grasp of the
target for the task), so a trial with it measures the robot side alone: transforms, planning
and physics. ``ModelPredictor`` wraps anything with GraspCLIP's ``predict(image, instruction,
top_k)``; it sees only the RGB image and the instruction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from ..errors import GraspclipError
from ..grasp import Grasp
from ..reranking import predict_with


@dataclass(frozen=True)
class Observation:
    """What a predictor is given. The ground-truth fields are for the oracle; models ignore them."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 metres
    instruction: str
    top_k: int
    # ---- ground truth (oracle only) ----
    scene: object  # graspclip.scenes.Scene
    target_index: int
    task: str
    category: str | None  # the category the instruction names; None for a task-only instruction


class GraspPredictor(Protocol):
    name: str

    def __call__(self, observation: Observation) -> list[Grasp]: ...


class OraclePredictor:
    """Ground truth: the target's valid annotated grasps for the task, in a seeded random order."""

    name = "oracle"
    uses_ground_truth = True  # its labels describe the layout as first seen: no second look

    def __init__(self, seed: int = 0, ontology=None) -> None:
        from ..ontology import load_ontology

        self.seed = seed
        self.ontology = ontology or load_ontology()

    def __call__(self, obs: Observation) -> list[Grasp]:
        from ..scenes import task_annotations

        annotations = [a for a in task_annotations(obs.scene, self.ontology)
                       if a.object_index == obs.target_index and a.task == obs.task]
        if not annotations:
            return []
        grasps = list(annotations[0].grasps)
        rng = np.random.default_rng([self.seed, int(obs.scene.seed), obs.target_index])
        return [grasps[i] for i in rng.permutation(len(grasps))[:obs.top_k]]


class ModelPredictor:
    """A trained model: ``model.predict(rgb, instruction, top_k)`` (e.g. GraspCLIP); with ``look``
    (a ``SecondLook``) its top candidates reordered by the model's second look."""

    def __init__(self, model, name: str = "model", look=None) -> None:
        self.model = model
        self.name = name
        self.look = look

    def __call__(self, obs: Observation) -> list[Grasp]:
        return list(predict_with(self.model, self.look, obs.rgb, obs.instruction, top_k=obs.top_k))


def load_predictor(spec: str, seed: int = 0, second_look: bool = False) -> Callable[[Observation], list[Grasp]]:
    """``"oracle"``, ``"shipped"`` (the installed model) or a saved model directory; ``second_look``:
    with the model's second look (``graspclip.models.second_look``)."""
    if spec == "oracle":
        if second_look:
            raise GraspclipError("--second-look needs a model (--model shipped or a directory), not the oracle")
        return OraclePredictor(seed)
    from ..models.graspclip import GraspCLIP

    try:
        model = GraspCLIP.from_pretrained(None if spec == "shipped" else spec)
    except FileNotFoundError as exc:
        raise GraspclipError(f"--model {spec}: {exc}") from None
    look = None
    if second_look:
        from ..models.second_look import SecondLook

        look = SecondLook.from_pretrained(None if spec == "shipped" else spec)
    return ModelPredictor(model, name=f"{spec}+look" if second_look else spec, look=look)
