"""Grasps <-> dense maps: training targets and decoding of predictions.

One :class:`GraspMapCodec` owns every constant that both directions need (number of angle
bins, the width normaliser, the centre fraction), so a model trained with a codec is decoded
with the same codec: a width cannot be trained at one scale and decoded at another (the
GR-ConvNet x150 vs /112 bug). The codec is saved with a model's config.

Maps may be smaller than the input image by any factor ``scale = map_size / input_size``
(the same in x and y). Widths are normalised in *input* pixels, so the width target does not
depend on the map resolution.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from .grasp import Grasp, normalize_angle

NUM_ANGLE_BINS = 120  # the paper's discretisation of [-pi/2, pi/2)
MAX_WIDTH_PX = 160.0  # width map value 1.0 == this many input pixels (half a 320-px input)
CENTRE_FRACTION = 1.0 / 3.0  # quality target covers the middle third of the opening (GR-ConvNet)
DEFAULT_JAW_HEIGHT_PX = 20.0  # jaw size h for a 2F-85-like gripper at the dataset's camera height
QUALITY_SIGMA = 2.0  # Gaussian smoothing of the quality map before the argmax, in map pixels
WIDTH_SIGMA = 1.0  # smoothing of the width map, in map pixels
PEAK_MIN_DISTANCE_PX = 20.0  # top-k peaks at least this far apart, in input pixels
PEAK_BLOB_FRACTION = 0.5  # a peak's position is the centroid of its pixels above half its value


@dataclass(frozen=True)
class GraspMapCodec:
    num_bins: int = NUM_ANGLE_BINS
    max_width: float = MAX_WIDTH_PX
    centre_fraction: float = CENTRE_FRACTION
    jaw_height: float = DEFAULT_JAW_HEIGHT_PX
    quality_sigma: float = QUALITY_SIGMA
    width_sigma: float = WIDTH_SIGMA
    peak_min_distance: float = PEAK_MIN_DISTANCE_PX

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "GraspMapCodec":
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"unknown map codec keys: {sorted(unknown)}")
        return cls(**d)

    # ---- angle bins -----------------------------------------------------------------------
    @property
    def bin_size(self) -> float:
        return math.pi / self.num_bins

    def angle_to_bin(self, theta: float) -> int:
        return int((normalize_angle(theta) + math.pi / 2) // self.bin_size) % self.num_bins

    def bin_to_angle(self, k: int) -> float:
        return -math.pi / 2 + (k + 0.5) * self.bin_size

    # ---- encoding -------------------------------------------------------------------------
    @staticmethod
    def _scale(input_size: tuple[int, int], map_size: tuple[int, int]) -> float:
        (hi, wi), (hm, wm) = input_size, map_size
        sx, sy = wm / wi, hm / hi
        if not math.isclose(sx, sy, rel_tol=0.01):
            raise ValueError(f"map {map_size} is not a uniform rescale of input {input_size}")
        return sx

    def encode(self, grasps: Sequence[Grasp], input_size: tuple[int, int],
               map_size: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
        """Target maps for ``grasps`` (input pixels) at ``map_size`` = (h, w).

        Returns ``quality`` (h, w) in {0, 1}, ``angle`` (num_bins, h, w) multi-hot and
        ``width`` (h, w) in [0, 1]. Where rectangles overlap, quality is their union, angle
        bins are the union of their bins and the width is their mean, so no grasp silently
        overwrites another.
        """
        map_size = tuple(input_size) if map_size is None else tuple(map_size)
        s = self._scale(input_size, map_size)
        h, w = map_size
        quality = np.zeros((h, w), np.float32)
        angle = np.zeros((self.num_bins, h, w), np.float32)
        width_sum = np.zeros((h, w), np.float32)
        count = np.zeros((h, w), np.float32)
        for g in grasps:
            centre = Grasp(g.x * s, g.y * s, g.theta, g.width * s * self.centre_fraction, g.height * s)
            region = centre.mask((h, w))
            col, row = int(math.floor(centre.x)), int(math.floor(centre.y))
            if 0 <= row < h and 0 <= col < w:
                region[row, col] = True  # tiny grasps still mark the pixel holding their centre
            if not region.any():
                continue
            quality[region] = 1.0
            angle[self.angle_to_bin(g.theta)][region] = 1.0
            width_sum[region] += min(g.width / self.max_width, 1.0)
            count[region] += 1
        width = np.divide(width_sum, count, out=np.zeros_like(width_sum), where=count > 0)
        return {"quality": quality, "angle": angle, "width": width}

    # ---- decoding -------------------------------------------------------------------------
    def decode(self, quality: np.ndarray, angle: np.ndarray, width: np.ndarray,
               input_size: tuple[int, int], top_k: int = 1) -> list[Grasp]:
        """Ranked grasps (input pixels) from prediction maps.

        ``quality`` (h, w) probabilities, ``angle`` (num_bins, h, w) scores (logits or
        probabilities), ``width`` (h, w) in [0, 1]. The quality map is Gaussian-smoothed and its
        peaks, at least ``peak_min_distance`` input pixels apart, are taken best first; each
        peak's angle is its argmax bin and its width the smoothed width map there.
        """
        from scipy.ndimage import gaussian_filter, maximum_filter

        if top_k < 1:
            raise ValueError(f"top_k must be >= 1, got {top_k}")
        quality = np.asarray(quality, np.float64)
        if quality.ndim != 2 or angle.shape != (self.num_bins, *quality.shape) or width.shape != quality.shape:
            raise ValueError(f"map shapes do not match: quality {quality.shape}, angle {angle.shape}, "
                             f"width {width.shape} (expected {self.num_bins} angle bins)")
        s = self._scale(input_size, quality.shape)
        q = gaussian_filter(quality, self.quality_sigma)
        # Width smoothed as a quality-weighted average, so the zeros around a thin grasp region
        # do not drag its width down.
        weight = gaussian_filter(quality, self.width_sigma)
        w = gaussian_filter(np.asarray(width, np.float64) * quality, self.width_sigma)
        w = np.divide(w, weight, out=np.asarray(width, np.float64).copy(), where=weight > 1e-6)

        min_dist = max(1.0, self.peak_min_distance * s)
        # Local maxima with some quality: an all-zero background is not a grasp.
        peaks = (q == maximum_filter(q, size=3, mode="constant", cval=-np.inf)) & (q > 0)
        rows, cols = np.nonzero(peaks)
        order = np.argsort(-q[rows, cols], kind="stable")
        chosen: list[tuple[float, float]] = []
        scores: list[float] = []
        def far_enough(r: float, c: float) -> bool:
            return all((r - r2) ** 2 + (c - c2) ** 2 >= min_dist ** 2 for r2, c2 in chosen)

        for i in order:
            if not far_enough(rows[i], cols[i]):  # cheap test first: most candidates sit on a taken blob
                continue
            r, c = self._peak_centre(q, int(rows[i]), int(cols[i]), s)
            if far_enough(r, c):
                chosen.append((r, c))
                scores.append(float(q[rows[i], cols[i]]))  # the peak's value ranks it
                if len(chosen) == top_k:
                    break
        grasps = []
        for (r, c), score in zip(chosen, scores):
            ri, ci = int(round(r)), int(round(c))
            k = int(np.argmax(angle[:, ri, ci]))
            grasps.append(Grasp(x=(c + 0.5) / s, y=(r + 0.5) / s, theta=self.bin_to_angle(k),
                                width=float(np.clip(w[ri, ci], 0.0, 1.0)) * self.max_width,
                                height=self.jaw_height, score=score))
        return grasps

    def _peak_centre(self, q: np.ndarray, r: int, c: int, scale: float) -> tuple[float, float]:
        """Sub-pixel centre of a peak: the quality-weighted centroid of its blob.

        A saturated quality map is flat over a whole grasp region, where the argmax alone could
        land anywhere on it. The blob is the 8-connected set of pixels above PEAK_BLOB_FRACTION of
        the peak value, looked for within half the largest grasp around the peak; separate objects
        stay separate blobs because the table between them scores low.
        """
        from scipy.ndimage import label

        rad = int(math.ceil(self.max_width * scale / 2)) + 1
        r0, c0 = max(r - rad, 0), max(c - rad, 0)
        window = q[r0:r + rad + 1, c0:c + rad + 1]
        labels, _ = label(window >= q[r, c] * PEAK_BLOB_FRACTION, structure=np.ones((3, 3), dtype=bool))
        rr, cc = np.nonzero(labels == labels[r - r0, c - c0])
        weights = window[rr, cc]
        return (r0 + float((rr * weights).sum() / weights.sum()),
                c0 + float((cc * weights).sum() / weights.sum()))
