"""A second look's torch-free half: its config, and what it does with a model's grasps.

``graspclip.models.second_look.SecondLook`` (PyTorch) and ``graspclip.onnx.runtime.OnnxSecondLook``
(ONNX Runtime) each score the model's top candidates with their own network (``candidate_scores``);
both rerank and predict through :class:`Reranker`, so the same scores give the same order; callers with
an optional look predict through :func:`predict_with`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .grasp import Grasp
from .inference import to_rgb_uint8


@dataclass
class SecondLookConfig:
    categories: list[str] = field(default_factory=list)  # the classifier's outputs, in order
    crop_side: int = 128  # original image pixels
    crop_input: int = 224  # the crop's side as the encoder sees it
    top_k: int = 3  # candidates reranked (chosen on data/val: docs/training.md, "A second look")
    alpha: float = 1.0  # weight of the model's own logit
    beta: float = 0.0  # weight of the crop's match with the instruction


class Reranker:
    """The model's top ``config.top_k`` reordered by ``candidate_scores``, highest first (ties keep the
    model's order)."""

    config: SecondLookConfig

    def candidate_scores(self, model, rgb: np.ndarray, instruction: str, head: Sequence[Grasp],
                         side: int) -> np.ndarray:
        """(K,) scores of ``head``'s grasps, from ``side``-pixel crops of ``rgb`` around their centres."""
        raise NotImplementedError

    def candidates(self, top_k: int) -> int:
        """How many of the model's grasps to rerank so that ``top_k`` come back."""
        return max(top_k, self.config.top_k)

    def rerank(self, model, rgb, instruction: str, grasps: Sequence[Grasp], scale: float = 1.0) -> list[Grasp]:
        """``grasps`` (the model's, best first, in pixels of ``rgb``) with the first ``top_k`` reordered.
        ``scale``: pixels of ``rgb`` per original image pixel (a letterboxed input's), for the crop's side."""
        head, tail = list(grasps[:self.config.top_k]), list(grasps[self.config.top_k:])
        if len(head) < 2:
            return list(grasps)
        side = max(1, round(self.config.crop_side * scale))
        scores = np.asarray(self.candidate_scores(model, to_rgb_uint8(rgb), instruction, head, side))
        return [head[i] for i in np.argsort(-scores, kind="stable")] + tail

    def predict(self, model, image, instruction: str, top_k: int = 1, encoding=None, return_maps: bool = False):
        """``model.predict`` with this look: the model's top ``max(top_k, config.top_k)``, reranked, the
        first ``top_k`` kept. ``encoding``: ``model.encode_image(image)`` if the caller has it already."""
        encoding = model.encode_image(image) if encoding is None else encoding
        out = model.predict(encoding, instruction, top_k=self.candidates(top_k), return_maps=return_maps)
        grasps, maps = out if return_maps else (out, None)
        grasps = self.rerank(model, image, instruction, grasps)[:top_k]
        return (grasps, maps) if return_maps else grasps


def predict_with(model, look: Reranker | None, image, instruction: str, top_k: int = 1, encoding=None,
                 return_maps: bool = False):
    """``model.predict``, reranked by ``look`` where there is one (``encoding``: the image's, if at hand)."""
    if look is not None:
        return look.predict(model, image, instruction, top_k, encoding=encoding, return_maps=return_maps)
    maps = {"return_maps": True} if return_maps else {}  # a model may take predict(image, instruction, top_k) only
    return model.predict(image if encoding is None else encoding, instruction, top_k=top_k, **maps)
