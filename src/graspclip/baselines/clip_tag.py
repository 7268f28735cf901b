"""CLIP+TAG (Gadre et al.'s CLIP grounding before a task-agnostic detector): the instruction is
grounded at pixel level by Grad-CAM over an image-text similarity, and the map, scaled to [0, 1],
is multiplied into each of TAG's candidates' quality at its centre; the products rank them."""

from __future__ import annotations

from typing import Sequence

import torch

from ..grasp import Grasp
from ..models.features import VisualFeatures
from .similarity import ImageTextSimilarity, grad_cam
from .tag import TAG_CANDIDATES, TagMethod

MIN_PEAK = 1e-12  # a Grad-CAM map with no positive value leaves TAG's own order


def normalised(cam: torch.Tensor) -> torch.Tensor:
    """``cam`` / its maximum (the map's scale carries no meaning), or all ones if it is all zero."""
    peak = float(cam.max())
    return cam / peak if peak > MIN_PEAK else torch.ones_like(cam)


def value_at(cam: torch.Tensor, x: float, y: float) -> float:
    h, w = cam.shape
    return float(cam[min(max(int(y), 0), h - 1), min(max(int(x), 0), w - 1)])


class GradCamTAG(TagMethod):
    def __init__(self, tag, similarity: ImageTextSimilarity, candidates: int = TAG_CANDIDATES):
        super().__init__(tag, candidates)
        self.similarity = similarity

    def grounding(self, encodings: Sequence, instructions: Sequence[str]) -> torch.Tensor:
        """(B, S, S) Grad-CAM maps in the input frame, each scaled to [0, 1]."""
        high = VisualFeatures.cat([e.visual for e in encodings]).high
        size = self.config.input_size
        cams = grad_cam(self.similarity, high, self.encode_text(list(instructions)), (size, size))
        return torch.stack([normalised(c) for c in cams.cpu()])

    def predict_batch(self, encodings: Sequence, instructions: Sequence[str], top_k: int = 1) -> list[list[Grasp]]:
        out = []
        for enc, ranked, cam in zip(encodings, self.tag_predict(encodings, top_k),
                                    self.grounding(encodings, instructions)):
            scored = []
            for g in ranked:
                at = enc.transform.to_input(g)  # the map lies over the letterboxed input
                scored.append(g.with_score((g.score or 0.0) * value_at(cam, at.x, at.y)))
            out.append(sorted(scored, key=lambda g: -g.score)[:top_k])  # stable: ties keep TAG's order
        return out
