"""Pictures of grasps: ranked grasps and a quality heatmap drawn over an image."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from PIL import Image

from .grasp import Grasp

HEATMAP_ALPHA = 0.45  # how strongly the quality heatmap tints the image
BEST_COLOR = (230, 30, 30)  # the top-1 grasp, as in the paper's red-blue rectangles
OTHER_COLOR = (255, 190, 0)  # lower-ranked grasps
JAW_COLOR = (30, 90, 255)


def heatmap_rgb(values: np.ndarray) -> np.ndarray:
    """A (H, W) map in [0, 1] as an (H, W, 3) uint8 'inferno'-like ramp: dark -> red -> yellow."""
    v = np.clip(np.asarray(values, np.float32), 0.0, 1.0)
    r = np.clip(3.0 * v, 0, 1)
    g = np.clip(3.0 * v - 1.0, 0, 1)
    b = np.clip(3.0 * v - 2.0, 0, 1) * 0.8 + 0.2 * (1 - v) * (v > 0.02)
    return (np.stack([r, g, b], axis=-1) * 255).astype(np.uint8)


def overlay(image: np.ndarray | Image.Image, grasps: Sequence[Grasp] = (),
            heatmap: np.ndarray | None = None, line_width: int = 2) -> Image.Image:
    """The image with ``heatmap`` (any size, resized to the image) blended in and ``grasps`` drawn.

    The first grasp is drawn last and in ``BEST_COLOR`` so it stays on top. The heatmap is
    coloured at its own size and blended in 8 bits by PIL: float arrays at the image's size cost
    ~40 bytes a pixel (4.7 GB for an 8192 x 8192 image), this ~10.
    """
    base = image.convert("RGB") if isinstance(image, Image.Image) else Image.fromarray(np.asarray(image)).convert("RGB")
    if heatmap is not None:
        values = np.clip(np.asarray(heatmap, np.float32), 0.0, 1.0)
        heat = Image.fromarray(heatmap_rgb(values)).resize(base.size, Image.BILINEAR)
        weight = Image.fromarray(np.round(values * 255).astype(np.uint8)).resize(base.size, Image.BILINEAR)
        weight = weight.point(lambda v: round(v * HEATMAP_ALPHA))  # a 256-entry lookup table, in place of floats
        base = Image.composite(heat, base, weight)
    for rank in reversed(range(len(grasps))):
        color = BEST_COLOR if rank == 0 else OTHER_COLOR
        grasps[rank].draw(base, color=color, jaw_color=JAW_COLOR, line_width=line_width)
    return base
