"""Evaluation on one split side with the field's metric: top-1 success and J@k, with Wilson intervals.

Predictions and ground truth live in the same frame: the dataset letterboxes each scene to the
model's square input as ``predict`` does (for a square scene: a plain resize), and its
ground-truth grasps with it; predictions are decoded in that input frame, never on the padding
of a non-square image, so nothing is rescaled between the two. The exact polygon IoU does not
change under the letterbox's uniform scale, so this is also the score in the image's own pixels.

GR-ConvNet-comparable numbers (``report.pixel``, on by default for imported datasets): the same
success test ("angle within 30 deg and IoU > 0.25 against any ground-truth rectangle") the way
GR-ConvNet computes it on Cornell / Jacquard: IoU of rasterised masks (a pixel counts when its
centre is inside, one sample per pixel) in the image's own pixel frame (predictions and ground
truth mapped back through the letterbox), with the predicted rectangle's jaw size set to half its
opening, as GR-ConvNet draws its predictions.

Evaluation reads the test side. The training side is only read when asked for by name
(``side="train"``), and the report then says so; a dataset object passed in must be of the side
asked for, so a training dataset cannot be evaluated as if it were the test set by mistake.
Imported splits may also have a ``val`` side.
"""

from __future__ import annotations

import math
import os
from collections import defaultdict
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader, Dataset, Subset

from .errors import GraspclipError
from .failures import FailureModes, classify, nearest_centre_distance
from .grasp import Grasp, angle_difference
from .metrics import (ANGLE_TOLERANCE_DEG, IOU_THRESHOLD, SuccessRate, grasp_success, success_rate,
                      top_k_success)

DEFAULT_TOP_K = 5  # CROG / OCID-VLG report J@1 and J@5
EVAL_BATCH_SIZE = 8
EVAL_SEED = 0  # fixes each test sample's instruction; the same for every run, so runs compare
SIDES = ("train", "val", "test")  # val: imported splits only (OCID-VLG)
GENERATED_SIDES = ("train", "test")  # the sides of a dataset that names no splits of its own
# Breakdown name -> meta key. Categories only for single-target instructions: a task-only
# sample's "target category" is just the first of several valid objects.
BREAKDOWNS = {"kind": "kind", "task": "task", "category": "target_category"}
SINGLE_TARGET_KINDS = ("object", "referring", "task_agnostic")
FAILURE_BREAKDOWNS = {"task": "task", "category": "target_category"}  # failure modes per value (JSON only)
GRCONVNET_SUPERSAMPLE = 1  # GR-ConvNet rasterises one sample per pixel (graspclip.grasp.Grasp.pixel_iou)
GRCONVNET_JAW_RATIO = 0.5  # GR-ConvNet's predicted rectangle: jaw size = opening / 2
PIXEL_PROTOCOL = {"iou": "pixel masks, one sample per pixel", "frame": "the image's own pixels",
                  "predicted_jaw": "opening / 2", "angle_tolerance_deg": ANGLE_TOLERANCE_DEG,
                  "iou_threshold": IOU_THRESHOLD}


@dataclass(frozen=True)
class EvalReport:
    split: str
    side: str
    templates: str
    top_k: int
    n: int
    success: SuccessRate  # top-1
    j_at_k: SuccessRate  # any of the top-k
    breakdown: dict[str, dict[str, SuccessRate]]  # "kind" / "task" / "category" -> value -> top-1 rate
    # GR-ConvNet-comparable "success" and "j_at_k" (module docstring), or None when not computed.
    pixel: dict[str, SuccessRate] | None = None
    pixel_frame: str | None = None  # "original" (through the letterbox) or "input" (no transform known)
    failures: FailureModes | None = None  # where the top-1 grasps land (graspclip.failures)
    failures_by: dict[str, dict[str, FailureModes]] | None = None  # "task" / "category" -> value -> modes
    left_out: int = 0  # samples of the side without any ground truth (imported data): not scored

    def to_dict(self) -> dict:
        def rate(r: SuccessRate) -> dict:
            def num(x: float) -> float | None:  # NaN (no samples) is not JSON
                return None if math.isnan(x) else x

            return {"successes": r.successes, "n": r.n, "rate": num(r.rate), "ci_low": num(r.ci_low),
                    "ci_high": num(r.ci_high)}

        out = {"split": self.split, "side": self.side, "templates": self.templates, "top_k": self.top_k,
               "n": self.n, "left_out_without_ground_truth": self.left_out, "success": rate(self.success),
               f"j_at_{self.top_k}": rate(self.j_at_k),
               "breakdown": {k: {v: rate(r) for v, r in group.items()} for k, group in self.breakdown.items()}}
        if self.failures is not None:
            out["failure_modes"] = self.failures.to_dict()
            out["failure_modes_by"] = {k: {v: f.to_dict() for v, f in sorted(g.items())}
                                       for k, g in (self.failures_by or {}).items()}
        if self.pixel is not None:
            out["grconvnet"] = {"success": rate(self.pixel["success"]),
                                f"j_at_{self.top_k}": rate(self.pixel["j_at_k"]),
                                "protocol": {**PIXEL_PROTOCOL, "frame": self._frame_text()}}
        return out

    def _frame_text(self) -> str:
        return PIXEL_PROTOCOL["frame"] if self.pixel_frame == "original" else "the model's input (no letterbox known)"

    def format(self) -> str:
        lines = [f"split {self.split}, {self.side} side, {self.templates} templates: {self.n} samples"]
        if self.left_out:
            lines.append(f"  {self.left_out} samples without ground truth left out (nothing to score them against)")
        if self.side == "train":
            lines.append("NOTE: these are TRAINING samples (--side train); this is not a generalisation result")
        elif self.side == "val":
            lines.append("NOTE: the validation side (--side val), not the test side")
        lines += [f"  top-1 success  {self.success}", f"  J@{self.top_k:<12} {self.j_at_k}"]
        if self.pixel is not None:
            lines += [f"  GR-ConvNet-comparable (pixel IoU in {self._frame_text()}, predicted jaw = opening / 2):",
                      f"    top-1 success  {self.pixel['success']}", f"    J@{self.top_k:<12} {self.pixel['j_at_k']}"]
        if self.failures is not None:
            lines.append("  where the top-1 grasp lands:")
            lines += self.failures.format()
        for name, group in self.breakdown.items():
            lines.append(f"  by {name}:")
            width = max((len(v) for v in group), default=0)
            lines += [f"    {v:<{width}}  {r}" for v, r in sorted(group.items())]
        return "\n".join(lines)


def _open_dataset(model: nn.Module, data, split: str, side: str, templates: str, seed: int) -> Dataset:
    if isinstance(data, (str, os.PathLike)):
        from .data.dataset import GraspDataset

        from .data.dataset import has_masks

        masks = has_masks(data, split, side)
        return GraspDataset(data, split, side=side, image_size=model.config.input_size, templates=templates,
                            seed=seed, fit="letterbox", with_masks=masks)
    reader = getattr(data, "reader", None)
    sides = reader.splits.get(split, GENERATED_SIDES) if hasattr(reader, "splits") else GENERATED_SIDES
    if side not in sides:
        raise GraspclipError(f"unknown side {side!r} for the {split} split; choose one of {', '.join(sides)}")
    for name, wanted in (("side", side), ("split", split), ("templates", templates)):
        have = getattr(data, name, wanted)
        if have != wanted:
            raise GraspclipError(f"the dataset passed in has {name} {have!r}, but evaluation was asked for {wanted!r}")
    return data


def evenly_spaced(n: int, limit: int | None) -> list[int]:
    """``limit`` indices spread over range(n) (all of them when limit is None or >= n)."""
    if limit is None or limit >= n:
        return list(range(n))
    return sorted(set(np.linspace(0, n - 1, limit).round().astype(int).tolist()))


def input_encodings(model: nn.Module, images: torch.Tensor, features=None, letterboxes: Sequence | None = None) -> list:
    """ImageEncodings of a batch of preprocessed square images, each in its own frame (an identity
    letterbox). ``features`` (a FeatureCache) supplies the frozen visual features when given;
    ``letterboxes`` (the dataset's, ``batch["letterbox"]``) mark where each image lies in its
    input, so that no grasp is placed on the padding of a non-square image."""
    from .models import ImageEncoding
    from .inference import LetterboxTransform

    size = model.config.input_size
    if tuple(images.shape[1:]) != (3, size, size):
        raise GraspclipError(f"images are {tuple(images.shape[1:])}, the model takes (3, {size}, {size}); "
                             "build the dataset with image_size=model.config.input_size")
    visual = features.visual(images) if features is not None else model.encode_visual(images)
    whole = (0, 0, size, size)
    regions = [t.region for t in letterboxes] if letterboxes is not None else [whole] * len(images)
    # Input frame in and out (scale 1, no shift); only the valid region differs per image.
    return [ImageEncoding(visual[i], LetterboxTransform((size, size), size, 1.0, (0, 0), regions[i]))
            for i in range(len(images))]


def predict_grasps(model: nn.Module, images: torch.Tensor, instructions: Sequence[str], top_k: int,
                   features=None, letterboxes: Sequence | None = None) -> list[list[Grasp]]:
    """Ranked grasps in the input frame for a batch of preprocessed square images.

    ``features`` (a FeatureCache) supplies the frozen visual features when given; ``letterboxes``
    as for :func:`input_encodings`.
    """
    encodings = input_encodings(model, images, features, letterboxes)
    return model.predict_batch(encodings, list(instructions), top_k=top_k)


def predict_samples(model: nn.Module, batch: dict, top_k: int, features=None) -> list[list[Grasp]]:
    """Ranked grasps for a collated batch: the model's own ``predict_samples(batch, top_k, features=)``
    when it has one (methods that read more of a sample than its image and instruction, such as the
    OG+TAG baseline's instance masks), else :func:`predict_grasps` on the images and instructions."""
    if hasattr(model, "predict_samples"):
        return model.predict_samples(batch, top_k, features=features)
    return predict_grasps(model, batch["image"], batch["instruction"], top_k, features, batch.get("letterbox"))


class WithSecondLook(nn.Module):
    """``model`` whose top-K are reordered by its second look (``graspclip.models.second_look``), as
    ``evaluate`` and the comparison scripts see a model: ``config``, ``predict_samples``."""

    def __init__(self, model: nn.Module, look: nn.Module):
        super().__init__()
        self.model, self.look = model, look
        self.config = model.config

    def predict_samples(self, batch: dict, top_k: int, features=None) -> list[list[Grasp]]:
        k = self.look.candidates(top_k)
        letterboxes = batch.get("letterbox")
        preds = predict_grasps(self.model, batch["image"], batch["instruction"], k, features, letterboxes)
        out = []
        for i, ranked in enumerate(preds):  # the input frame: crops of the letterboxed image, at its scale
            rgb = batch["image"][i].permute(1, 2, 0).mul(255).round().to(torch.uint8).numpy()
            scale = letterboxes[i].scale if letterboxes is not None else 1.0
            out.append(self.look.rerank(self.model, rgb, batch["instruction"][i], ranked, scale=scale)[:top_k])
        return out


def grconvnet_success(pred: Grasp, gts: Sequence[Grasp], shape: tuple[int, int]) -> bool:
    """GR-ConvNet's test on an image of ``shape`` (H, W): some ground truth within the angle
    tolerance whose pixel IoU with ``pred`` (jaw = opening / 2) exceeds the threshold."""
    from dataclasses import replace

    rect = replace(pred, height=pred.width * GRCONVNET_JAW_RATIO)
    tol = math.radians(ANGLE_TOLERANCE_DEG)
    reach = math.hypot(rect.width, rect.height) / 2
    for gt in gts:
        if angle_difference(rect.theta, gt.theta) >= tol:
            continue
        if math.hypot(rect.x - gt.x, rect.y - gt.y) > reach + math.hypot(gt.width, gt.height) / 2:
            continue  # disjoint rectangles share no pixel: skip the rasterisation
        if rect.pixel_iou(gt, shape, supersample=GRCONVNET_SUPERSAMPLE) > IOU_THRESHOLD:
            return True
    return False


def _imported(dataset) -> bool:
    return bool(getattr(getattr(dataset, "reader", None), "imported", False))


def evaluate(model: nn.Module, data, split: str = "scene", side: str = "test", templates: str = "train",
             top_k: int = DEFAULT_TOP_K, seed: int = EVAL_SEED, batch_size: int = EVAL_BATCH_SIZE,
             max_samples: int | None = None, features=None, progress: bool = False,
             pixel_iou: bool | None = None) -> EvalReport:
    """Top-1 success and J@``top_k`` of ``model`` on ``data`` (a dataset directory or a GraspDataset).

    ``max_samples`` evaluates that many evenly spaced samples (quick validation during training).
    ``pixel_iou`` adds the GR-ConvNet-comparable numbers (module docstring); None: for imported
    datasets only.
    """
    if side not in SIDES:
        raise GraspclipError(f"unknown side {side!r}; choose one of {', '.join(SIDES)}")
    if top_k < 1:
        raise GraspclipError(f"top_k must be >= 1, got {top_k}")
    from .data.dataset import collate_grasp_batch

    dataset = _open_dataset(model, data, split, side, templates, seed)
    pixel_iou = _imported(dataset) if pixel_iou is None else pixel_iou
    subset = Subset(dataset, evenly_spaced(len(dataset), max_samples))
    loader = DataLoader(subset, batch_size=batch_size, shuffle=False, collate_fn=collate_grasp_batch)
    top1: list[bool] = []
    any_k: list[bool] = []
    pixel_top1: list[bool] = []
    pixel_any_k: list[bool] = []
    frame = None
    groups: dict[str, dict[str, list[bool]]] = {name: defaultdict(list) for name in BREAKDOWNS}
    modes: list[str] = []
    distances: list[float | None] = []
    mode_groups: dict[str, dict[str, list[int]]] = {name: defaultdict(list) for name in FAILURE_BREAKDOWNS}
    ontology = _ontology(dataset)
    was_training = model.training
    model.eval()
    try:
        from tqdm.auto import tqdm

        for batch in tqdm(loader, desc="evaluate", unit="batch", disable=not progress, leave=False):
            preds = predict_samples(model, batch, top_k, features)
            letterboxes = batch.get("letterbox")
            for i, (ranked, gt_rows, meta) in enumerate(zip(preds, batch["grasps"], batch["meta"])):
                gts = [Grasp.from_array(r) for r in gt_rows.tolist()]
                ok = bool(ranked) and grasp_success(ranked[0], gts)
                top1.append(ok)
                first = ranked[0] if ranked else None
                masks = (batch["instance"][i].numpy(), batch["part"][i].numpy()) if "instance" in batch else (None, None)
                modes.append(classify(first, gts, ok, meta, *masks, ontology=ontology))
                to_px = letterboxes[i].to_original if letterboxes is not None else (lambda g: g)
                distances.append(nearest_centre_distance(None if first is None else to_px(first),
                                                         [to_px(g) for g in gts]))
                for name, key in FAILURE_BREAKDOWNS.items():
                    if name == "category" and meta.get("kind") not in SINGLE_TARGET_KINDS:
                        continue
                    if meta.get(key) is not None:
                        mode_groups[name][str(meta[key])].append(len(modes) - 1)
                any_k.append(bool(ranked) and top_k_success(ranked, gts, k=top_k))
                if pixel_iou:
                    if letterboxes is not None:  # back to the image's own pixels
                        t, frame = letterboxes[i], "original"
                        ranked_px, gts_px = [t.to_original(g) for g in ranked], [t.to_original(g) for g in gts]
                        shape = t.original_size
                    else:
                        size = model.config.input_size
                        ranked_px, gts_px, shape, frame = ranked, gts, (size, size), "input"
                    hits = [grconvnet_success(g, gts_px, shape) for g in ranked_px[:top_k]]
                    pixel_top1.append(bool(hits) and hits[0])
                    pixel_any_k.append(any(hits))
                for name, key in BREAKDOWNS.items():
                    if name == "category" and meta.get("kind") not in SINGLE_TARGET_KINDS:
                        continue
                    if meta.get(key) is not None:
                        groups[name][str(meta[key])].append(ok)
    finally:
        model.train(was_training)
    breakdown = {name: {v: success_rate(o) for v, o in g.items()} for name, g in groups.items() if g}
    pixel = {"success": success_rate(pixel_top1), "j_at_k": success_rate(pixel_any_k)} if pixel_iou else None
    failures = FailureModes.collect(modes, distances)
    failures_by = {name: {v: FailureModes.collect([modes[j] for j in idx], [distances[j] for j in idx])
                          for v, idx in g.items()} for name, g in mode_groups.items() if g}
    reader = getattr(dataset, "reader", None)
    left_out = reader.without_ground_truth(split, side) if hasattr(reader, "without_ground_truth") else 0
    return EvalReport(split, side, templates, top_k, len(top1), success_rate(top1), success_rate(any_k), breakdown,
                      pixel, frame if pixel_iou else None, failures, failures_by, left_out)


def _ontology(dataset):
    """The ontology for the part test of generated data; None for imported data (no task parts)."""
    if _imported(dataset):
        return None
    from .ontology import load_ontology

    return load_ontology()
