"""Training augmentations that move grasps with the pixels.

Geometry follows :mod:`graspclip.grasp` (x right, y down, theta counter-clockwise on screen):

* horizontal flip: ``x -> W - x``, ``theta -> -theta`` (the closing axis (cos t, -sin t) becomes
  (-cos t, -sin t), which is the axis of -t up to the half-turn symmetry);
* quarter turn counter-clockwise on screen (``np.rot90``): ``(x, y) -> (y, W - x)``,
  ``theta -> theta + pi/2``; the image becomes W x H;
* shift by whole pixels ``(dx, dy)``: ``x -> x + dx``; the image border is replicated into the
  uncovered band, label maps get "none" (-1) and depth 0 (no reading); grasps whose centre leaves
  the image are dropped;
* colour jitter (brightness, contrast, saturation): pixels only.

Continuous pixel coordinates make these exact: the pixel holding a grasp centre before is the
pixel holding it after, so a grasp stays on the same object in the transformed instance mask.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Sequence

import numpy as np

from ..grasp import Grasp

QUARTER_TURN = math.pi / 2
LABEL_FILL = -1  # segmentation value for "nothing" (graspclip.scenes' convention)
DEPTH_FILL = 0.0  # "no reading" in depth maps


@dataclass(frozen=True)
class Augment:
    """Random augmentation settings; ``Augment()`` is a sensible training default."""

    hflip: float = 0.5  # probability of a horizontal flip
    rot90: bool = True  # a uniformly random number of quarter turns
    max_shift: float = 0.1  # largest shift, as a fraction of the image side
    brightness: float = 0.2  # multiplicative factor drawn from [1 - b, 1 + b]
    contrast: float = 0.2
    saturation: float = 0.2

    def __post_init__(self) -> None:
        if not 0.0 <= self.hflip <= 1.0:
            raise ValueError(f"hflip is a probability, got {self.hflip}")
        for name in ("max_shift", "brightness", "contrast", "saturation"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {getattr(self, name)}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "Augment":
        unknown = set(d) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"unknown augmentation keys: {sorted(unknown)}")
        return cls(**d)

    def draw(self, rng: np.random.Generator) -> "AugmentDraw":
        """The random choices for one sample; every draw happens whatever the settings, so
        changing one setting does not change the others' draws."""
        flip = bool(rng.random() < self.hflip)
        turns = int(rng.integers(4))
        shift = rng.uniform(-self.max_shift, self.max_shift, 2)
        jitter = 1.0 + rng.uniform(-1.0, 1.0, 3) * (self.brightness, self.contrast, self.saturation)
        return AugmentDraw(flip, turns if self.rot90 else 0, float(shift[0]), float(shift[1]),
                           *(float(v) for v in jitter))

    def __call__(self, rng: np.random.Generator, image: np.ndarray, grasps: Sequence[Grasp],
                 labels: Sequence[np.ndarray] = (), depth: np.ndarray | None = None):
        """``self.draw(rng).apply(...)``: returns ``(image, grasps, labels, depth, draw)``."""
        d = self.draw(rng)
        return (*d.apply(image, grasps, labels, depth), d)


@dataclass(frozen=True)
class AugmentDraw:
    """One sample's augmentation: applied in the order flip, quarter turns, shift, colour."""

    flip: bool
    turns: int  # counter-clockwise quarter turns
    shift_x: float  # fractions of the image side
    shift_y: float
    brightness: float = 1.0
    contrast: float = 1.0
    saturation: float = 1.0

    def to_dict(self) -> dict:
        return asdict(self)

    def apply(self, image: np.ndarray, grasps: Sequence[Grasp], labels: Sequence[np.ndarray] = (),
              depth: np.ndarray | None = None):
        """Transform an (H, W, 3) uint8 image with its grasps, label maps and depth alike.

        Returns ``(image, grasps, labels, depth)``; grasps whose centre leaves the image are dropped.
        """
        kinds = ["image", *(["label"] * len(labels)), *(["depth"] if depth is not None else [])]
        arrays = [image, *labels, *([depth] if depth is not None else [])]
        grasps = list(grasps)
        if self.flip:
            arrays, grasps = [a[:, ::-1] for a in arrays], [hflip_grasp(g, image.shape[1]) for g in grasps]
        for _ in range(self.turns % 4):
            width = arrays[0].shape[1]
            arrays, grasps = [np.rot90(a) for a in arrays], [rot90_grasp(g, width) for g in grasps]
        h, w = arrays[0].shape[:2]
        dx, dy = int(round(self.shift_x * w)), int(round(self.shift_y * h))
        if dx or dy:
            arrays = [shift_array(a, dx, dy, kind) for a, kind in zip(arrays, kinds)]
            grasps = [g.translated(dx, dy) for g in grasps]
            grasps = [g for g in grasps if 0 <= g.x < w and 0 <= g.y < h]
        arrays = [np.ascontiguousarray(a) for a in arrays]
        out_image = colour_jitter(arrays[0], self.brightness, self.contrast, self.saturation)
        return out_image, grasps, arrays[1:1 + len(labels)], (arrays[-1] if depth is not None else None)


def hflip_grasp(g: Grasp, width: int) -> Grasp:
    return Grasp(width - g.x, g.y, -g.theta, g.width, g.height, g.score)


def rot90_grasp(g: Grasp, width: int) -> Grasp:
    """The grasp after ``np.rot90`` of an image ``width`` pixels wide (a CCW quarter turn on screen)."""
    return Grasp(g.y, width - g.x, g.theta + QUARTER_TURN, g.width, g.height, g.score)


def shift_array(a: np.ndarray, dx: int, dy: int, kind: str) -> np.ndarray:
    """``a`` moved by (dx, dy) pixels; "image" replicates its border, labels and depth get fills."""
    h, w = a.shape[:2]
    if kind == "image":
        rows = np.clip(np.arange(h) - dy, 0, h - 1)
        cols = np.clip(np.arange(w) - dx, 0, w - 1)
        return a[rows][:, cols]
    out = np.full_like(a, LABEL_FILL if kind == "label" else DEPTH_FILL)
    ys, yd = (slice(0, h - dy), slice(dy, h)) if dy >= 0 else (slice(-dy, h), slice(0, h + dy))
    xs, xd = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(-dx, w), slice(0, w + dx))
    out[yd, xd] = a[ys, xs]
    return out


LUMA = np.array([0.299, 0.587, 0.114], np.float32)  # ITU-R 601 weights for the grey image


def colour_jitter(image: np.ndarray, brightness: float, contrast: float, saturation: float) -> np.ndarray:
    """Scale brightness, contrast (about the mean grey) and saturation (towards grey) of uint8 RGB."""
    if brightness == contrast == saturation == 1.0:
        return image
    x = image.astype(np.float32) * brightness
    grey = x @ LUMA
    x = grey.mean() + (x - grey.mean()) * contrast
    grey = (x @ LUMA)[..., None]
    x = grey + (x - grey) * saturation
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)
