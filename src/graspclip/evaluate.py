"""Evaluation on one split side with the field's metric: top-1 success and J@k, with Wilson intervals.

Predictions and ground truth live in the same frame: the dataset resizes each scene to the
model's square input, and its ground-truth grasps with it; predictions are decoded in that input
frame (an identity letterbox), so nothing is rescaled between the two.

Evaluation reads the test side. The training side is only read when asked for by name
(``side="train"``), and the report then says so; a dataset object passed in must be of the side
asked for, so a training dataset cannot be evaluated as if it were the test set by mistake.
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
from .grasp import Grasp
from .metrics import SuccessRate, grasp_success, success_rate, top_k_success

DEFAULT_TOP_K = 5  # CROG / OCID-VLG report J@1 and J@5
EVAL_BATCH_SIZE = 8
EVAL_SEED = 0  # fixes each test sample's instruction; the same for every run, so runs compare
SIDES = ("train", "test")
# Breakdown name -> meta key. Categories only for object instructions: a task-only sample's
# "target category" is just the first of several valid objects.
BREAKDOWNS = {"kind": "kind", "task": "task", "category": "target_category"}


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

    def to_dict(self) -> dict:
        def rate(r: SuccessRate) -> dict:
            def num(x: float) -> float | None:  # NaN (no samples) is not JSON
                return None if math.isnan(x) else x

            return {"successes": r.successes, "n": r.n, "rate": num(r.rate), "ci_low": num(r.ci_low),
                    "ci_high": num(r.ci_high)}

        return {"split": self.split, "side": self.side, "templates": self.templates, "top_k": self.top_k,
                "n": self.n, "success": rate(self.success), f"j_at_{self.top_k}": rate(self.j_at_k),
                "breakdown": {k: {v: rate(r) for v, r in group.items()} for k, group in self.breakdown.items()}}

    def format(self) -> str:
        lines = [f"split {self.split}, {self.side} side, {self.templates} templates: {self.n} samples"]
        if self.side != "test":
            lines.append("NOTE: these are TRAINING samples (--side train); this is not a generalisation result")
        lines += [f"  top-1 success  {self.success}", f"  J@{self.top_k:<12} {self.j_at_k}"]
        for name, group in self.breakdown.items():
            lines.append(f"  by {name}:")
            width = max((len(v) for v in group), default=0)
            lines += [f"    {v:<{width}}  {r}" for v, r in sorted(group.items())]
        return "\n".join(lines)


def _open_dataset(model: nn.Module, data, split: str, side: str, templates: str, seed: int) -> Dataset:
    if isinstance(data, (str, os.PathLike)):
        from .data.dataset import GraspDataset

        return GraspDataset(data, split, side=side, image_size=model.config.input_size, templates=templates,
                            seed=seed)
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


def input_encodings(model: nn.Module, images: torch.Tensor, features=None) -> list:
    """ImageEncodings of a batch of preprocessed square images, each in its own frame (an identity
    letterbox). ``features`` (a FeatureCache) supplies the frozen visual features when given."""
    from .models import ImageEncoding
    from .models.preprocess import LetterboxTransform

    size = model.config.input_size
    if tuple(images.shape[1:]) != (3, size, size):
        raise GraspclipError(f"images are {tuple(images.shape[1:])}, the model takes (3, {size}, {size}); "
                             "build the dataset with image_size=model.config.input_size")
    visual = features.visual(images) if features is not None else model.encode_visual(images)
    identity = LetterboxTransform((size, size), size, 1.0, (0, 0), (0, 0, size, size))
    return [ImageEncoding(visual[i], identity) for i in range(len(images))]


def predict_grasps(model: nn.Module, images: torch.Tensor, instructions: Sequence[str], top_k: int,
                   features=None) -> list[list[Grasp]]:
    """Ranked grasps in the input frame for a batch of preprocessed square images.

    ``features`` (a FeatureCache) supplies the frozen visual features when given.
    """
    return model.predict_batch(input_encodings(model, images, features), list(instructions), top_k=top_k)


def predict_samples(model: nn.Module, batch: dict, top_k: int, features=None) -> list[list[Grasp]]:
    """Ranked grasps for a collated batch: the model's own ``predict_samples(batch, top_k, features=)``
    when it has one (methods that read more of a sample than its image and instruction, such as the
    OG+TAG baseline's instance masks), else :func:`predict_grasps` on the images and instructions."""
    if hasattr(model, "predict_samples"):
        return model.predict_samples(batch, top_k, features=features)
    return predict_grasps(model, batch["image"], batch["instruction"], top_k, features)


def evaluate(model: nn.Module, data, split: str = "scene", side: str = "test", templates: str = "train",
             top_k: int = DEFAULT_TOP_K, seed: int = EVAL_SEED, batch_size: int = EVAL_BATCH_SIZE,
             max_samples: int | None = None, features=None, progress: bool = False) -> EvalReport:
    """Top-1 success and J@``top_k`` of ``model`` on ``data`` (a dataset directory or a GraspDataset).

    ``max_samples`` evaluates that many evenly spaced samples (quick validation during training).
    """
    if side not in SIDES:
        raise GraspclipError(f"unknown side {side!r}; choose one of {', '.join(SIDES)}")
    if top_k < 1:
        raise GraspclipError(f"top_k must be >= 1, got {top_k}")
    from .data.dataset import collate_grasp_batch

    dataset = _open_dataset(model, data, split, side, templates, seed)
    subset = Subset(dataset, evenly_spaced(len(dataset), max_samples))
    loader = DataLoader(subset, batch_size=batch_size, shuffle=False, collate_fn=collate_grasp_batch)
    top1: list[bool] = []
    any_k: list[bool] = []
    groups: dict[str, dict[str, list[bool]]] = {name: defaultdict(list) for name in BREAKDOWNS}
    was_training = model.training
    model.eval()
    try:
        from tqdm.auto import tqdm

        for batch in tqdm(loader, desc="evaluate", unit="batch", disable=not progress, leave=False):
            preds = predict_samples(model, batch, top_k, features)
            for ranked, gt_rows, meta in zip(preds, batch["grasps"], batch["meta"]):
                gts = [Grasp.from_array(r) for r in gt_rows.tolist()]
                ok = bool(ranked) and grasp_success(ranked[0], gts)
                top1.append(ok)
                any_k.append(bool(ranked) and top_k_success(ranked, gts, k=top_k))
                for name, key in BREAKDOWNS.items():
                    if name == "category" and meta.get("kind") != "object":
                        continue
                    if meta.get(key) is not None:
                        groups[name][str(meta[key])].append(ok)
    finally:
        model.train(was_training)
    breakdown = {name: {v: success_rate(o) for v, o in g.items()} for name, g in groups.items() if g}
    return EvalReport(split, side, templates, top_k, len(top1), success_rate(top1), success_rate(any_k), breakdown)
