"""Distillation: a trained model's maps as a second target of a run (``--distill MODEL``).

The labels mark a few grasp centres per image and one angle bin at each; a trained model says
something at every pixel: how grasp-like it is (the quality map), and around its peaks which angle
and width it would read. A new decoder under a kept fusion (``--reinit decoder --freeze fusion ...``)
can learn from those maps what the old decoder read from the very same features, instead of
rediscovering it from the sparse labels (docs/training.md, Study 27).

The distillation term mirrors the label loss (``models.decoder.grasp_loss``), with the teacher's
probabilities as soft targets: beta * BCE(quality) over every pixel, and gamma * BCE(angle) +
BCE(width) over the pixels the teacher calls grasp-like (quality probability at least
``TEACHER_PIXEL_MIN``) and the labelled grasp pixels. The run's loss is the label loss plus
``distill_weight`` times this term; ``distill_quality_weight`` scales its quality part (at 0 the
teacher teaches the rectangle only, and the labels alone say which pixels are grasps).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..errors import GraspclipError
from ..models.decoder import grasp_pixel_terms

TEACHER_PIXEL_MIN = 0.05  # teacher quality probability from which a pixel's angle and width are targets
MATCHED_FIELDS = ("encoder", "input_size", "map_size")  # the teacher must read the student's cached features


class Teacher:
    """A frozen trained GraspCLIP whose output maps are the student's second target."""

    def __init__(self, model: nn.Module, weight: float, quality_weight: float = 1.0) -> None:
        self.model = model.eval().requires_grad_(False)
        self.weight = weight
        self.quality_weight = quality_weight

    @classmethod
    def load(cls, path: str, student: nn.Module, weight: float, quality_weight: float = 1.0) -> "Teacher":
        from ..models import GraspCLIP, ModelConfig
        from ..models.graspclip import CONFIG_NAME
        from ..models.serialization import check_saved_model

        if not hasattr(student, "decoder") or not hasattr(student.decoder, "angle_rows"):
            raise GraspclipError("--distill trains a GraspCLIP model's decoder from a teacher's maps; "
                                 "this run's model has no such decoder")
        config = ModelConfig.from_json((check_saved_model(path) / CONFIG_NAME).read_text(encoding="utf-8"))
        mine, theirs = student.config.to_dict(), config.to_dict()
        clash = [f"{k} {theirs[k]!r} (the run's model has {mine[k]!r})" for k in MATCHED_FIELDS if mine[k] != theirs[k]]
        if config.codec_obj.num_bins != student.codec.num_bins:
            clash.append(f"{config.codec_obj.num_bins} angle bins (the run's model has {student.codec.num_bins})")
        if clash:
            raise GraspclipError(f"--distill {path} cannot teach this run's model: {', '.join(clash)}")
        return cls(GraspCLIP.from_pretrained(path, encoder=student.encoder).to(student.device), weight, quality_weight)

    @torch.no_grad()
    def targets(self, visual, text, grasp_pixels: torch.Tensor) -> dict[str, torch.Tensor]:
        """The teacher's probabilities: ``quality`` (B, 1, h, w), and at ``pixels`` (B, h, w) bool
        (its grasp-like pixels and the labelled ones) ``angle`` (N, num_bins) and ``width`` (N,)."""
        out = self.model.forward_features(visual, text, angle_map=False)
        quality = torch.sigmoid(out["quality"])
        pixels = (quality[:, 0] >= TEACHER_PIXEL_MIN) | grasp_pixels
        return {"quality": quality, "pixels": pixels,
                "angle": torch.sigmoid(self.model.decoder.angle_rows(out["v_pred"], pixels)),
                "width": torch.sigmoid(out["width"][:, 0][pixels])}

    def loss(self, student: nn.Module, outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor]
             ) -> torch.Tensor:
        """``distill_weight`` x (quality_weight beta BCE(quality) + gamma BCE(angle) + BCE(width))."""
        c = student.config
        pixels = targets["pixels"]
        count = pixels.sum().clamp(min=1)
        quality = F.binary_cross_entropy_with_logits(outputs["quality"], targets["quality"])
        angle, width = grasp_pixel_terms(student.decoder.angle_rows(outputs["v_pred"], pixels), targets["angle"],
                                         outputs["width"][:, 0][pixels], targets["width"], count, c.angle_pos_weight)
        return self.weight * (self.quality_weight * c.beta * quality + c.gamma * angle + width)
