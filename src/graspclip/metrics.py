"""The field's grasp metric: angle within 30 deg (modulo pi) and Jaccard strictly above 0.25.

A predicted grasp is correct when *some* ground-truth grasp satisfies both tests at once
(Jiang et al.; GR-ConvNet; the GraspCLIP paper). J@k: any of the top-k predictions is correct.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

from .grasp import Grasp, angle_difference

ANGLE_TOLERANCE_DEG = 30.0
IOU_THRESHOLD = 0.25
CONFIDENCE_LEVEL = 0.95


def grasp_success(pred: Grasp, gts: Iterable[Grasp], angle_tol_deg: float = ANGLE_TOLERANCE_DEG,
                  iou_threshold: float = IOU_THRESHOLD, pixel_shape: tuple[int, int] | None = None) -> bool:
    """True when some ground truth is within ``angle_tol_deg`` (strictly) and IoU > ``iou_threshold``.

    ``pixel_shape`` = (H, W) switches to the rasterised IoU that GR-ConvNet-style papers report;
    by default the exact polygon IoU is used.
    """
    tol = math.radians(angle_tol_deg)
    for gt in gts:
        if angle_difference(pred.theta, gt.theta) >= tol:
            continue
        iou = pred.pixel_iou(gt, pixel_shape) if pixel_shape is not None else pred.iou(gt)
        if iou > iou_threshold:
            return True
    return False


def top_k_success(preds: Sequence[Grasp], gts: Sequence[Grasp], k: int = 1, **kwargs) -> bool:
    """J@k: any of the first ``k`` ranked predictions is a success."""
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    return any(grasp_success(p, gts, **kwargs) for p in preds[:k])


@dataclass(frozen=True)
class SuccessRate:
    successes: int
    n: int
    rate: float
    ci_low: float
    ci_high: float

    def __str__(self) -> str:
        return f"{100 * self.rate:.2f}% [{100 * self.ci_low:.1f}, {100 * self.ci_high:.1f}] (n={self.n})"


def success_rate(outcomes: Iterable[bool], confidence: float = CONFIDENCE_LEVEL) -> SuccessRate:
    """Success rate with a Wilson score interval (well behaved at 0 %, 100 % and small n)."""
    from scipy.stats import norm

    values = [bool(v) for v in outcomes]
    n, k = len(values), sum(values)
    if n == 0:
        return SuccessRate(0, 0, float("nan"), float("nan"), float("nan"))
    z = float(norm.ppf(0.5 + confidence / 2))
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return SuccessRate(k, n, p, max(0.0, centre - half), min(1.0, centre + half))
