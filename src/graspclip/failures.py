"""Where a top-1 grasp lands when it fails: read from the dataset's instance and part masks.

Every evaluated sample gets exactly one mode (:data:`MODES`), tested in this order:

* ``success``           the grasp passes the metric
* ``no_prediction``     the model gave no grasp
* ``off_object``        it holds no object: its centre and everything between its jaws is table
* ``wrong_object``      it holds an object that is not a target of the instruction
* ``wrong_part``        on a target, on a part the task does not need
* ``rectangle_angle``   on a needed part; some ground truth would pass with the predicted rectangle
                        turned to its angle (the angle is what fails)
* ``rectangle_offset``  on a needed part; no ground truth overlaps enough even at its own angle
                        (centre, width or jaw offsets)
* ``unknown``           the dataset has no masks (imported data), so the centre cannot be placed

What a grasp holds is read by ``data.regions.held_by``, as the simulated robot's perception check
reads it: the object covering most of its centre region, or where that is table (a grasp across a
ring handle's hole), of its whole opening.

Beside the mode, the distance from the top-1 centre to the nearest ground-truth centre, in the
image's own pixels (through the letterbox), separates near misses from far ones.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, replace
from typing import Iterable, Sequence

import numpy as np

from .data.regions import held_by, needed_parts
from .grasp import Grasp
from .metrics import IOU_THRESHOLD

MODES = ("success", "no_prediction", "off_object", "wrong_object", "wrong_part", "rectangle_angle",
         "rectangle_offset", "unknown")
NEAR_PX = 12.0  # a "near miss": top-1 centre within this many original-image pixels of a ground-truth centre


def classify(pred: Grasp | None, gts: Sequence[Grasp], ok: bool, meta: dict, instance: np.ndarray | None,
             part: np.ndarray | None, ontology=None) -> str:
    """The failure mode of one sample's top-1 grasp ``pred`` (input frame, as the masks)."""
    if ok:
        return "success"
    if pred is None:
        return "no_prediction"
    if instance is None or part is None:
        return "unknown"
    obj, part_id = held_by(pred, instance, part)
    if obj is None:
        return "off_object"
    targets = {int(t["index"]): t["category"] for t in meta.get("targets", [])}
    if obj not in targets:
        return "wrong_object"
    needed = needed_parts(ontology, targets[obj], meta.get("task"))
    if needed is not None and (part_id is None or ontology.parts[part_id] not in needed):
        return "wrong_part"
    if any(replace(pred, theta=g.theta).iou(g) > IOU_THRESHOLD for g in gts):
        return "rectangle_angle"
    return "rectangle_offset"


def nearest_centre_distance(pred: Grasp | None, gts: Sequence[Grasp]) -> float | None:
    if pred is None or not gts:
        return None
    return min(math.hypot(pred.x - g.x, pred.y - g.y) for g in gts)


@dataclass(frozen=True)
class FailureModes:
    """Counts of :data:`MODES` and the centre distances of a set of samples."""

    counts: dict[str, int]
    n: int
    distances: tuple[float, ...]  # original-image pixels, one per sample with a prediction and ground truth

    @classmethod
    def collect(cls, modes: Iterable[str], distances: Iterable[float | None]) -> "FailureModes":
        modes = list(modes)
        counts = Counter(modes)
        return cls({m: counts.get(m, 0) for m in MODES}, len(modes),
                   tuple(float(d) for d in distances if d is not None))

    def share(self, mode: str) -> float:
        return self.counts.get(mode, 0) / self.n if self.n else float("nan")

    @property
    def near_share(self) -> float:
        return float(np.mean([d <= NEAR_PX for d in self.distances])) if self.distances else float("nan")

    @property
    def median_distance(self) -> float:
        return float(np.median(self.distances)) if self.distances else float("nan")

    def to_dict(self) -> dict:
        num = lambda x: None if math.isnan(x) else round(x, 4)
        return {"n": self.n, "counts": dict(self.counts), "shares": {m: num(self.share(m)) for m in MODES},
                "centre_distance_px": {"median": num(self.median_distance), f"within_{NEAR_PX:g}px": num(self.near_share)}}

    def format(self, indent: str = "    ") -> list[str]:
        lines = [f"{indent}{m:<17} {100 * self.share(m):5.1f} %  ({self.counts[m]})" for m in MODES if self.counts[m]]
        lines.append(f"{indent}top-1 centre to nearest ground-truth centre: median {self.median_distance:.1f} px, "
                     f"{100 * self.near_share:.1f} % within {NEAR_PX:g} px (original image)")
        return lines
