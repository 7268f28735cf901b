"""Randomised table-top textures, drawn with numpy into the compiled model's texture buffer.

The MJCF declares a flat placeholder texture of ``TABLE_TEXTURE_PX`` squared; after compiling we
overwrite its pixels in ``model.tex_data`` (before the render context uploads textures), which
gives patterns MuJoCo's builtins lack (wood grain) without writing image files.
"""

from __future__ import annotations

import math

import numpy as np

TABLE_TEXTURE_NAME = "table_tex"
TABLE_TEXTURE_PX = 256
TABLE_TEXTURE_KINDS = ("wood", "checker", "plain", "speckle", "gradient")
WOOD_HUES = ((0.55, 0.38, 0.22), (0.75, 0.58, 0.40), (0.40, 0.26, 0.16), (0.85, 0.75, 0.60))
GRAIN_WAVES = 5  # sinusoids summed into the low-frequency warp of the wood grain
CHECKER_SQUARES = (4, 16)  # half the squares per texture side (the texture spans 1/texrepeat of the table)
SPECKLE_TONE_STD = 0.15  # colour distance of speckle flecks from the base colour


def _random_colour(rng: np.random.Generator, lo: float = 0.1, hi: float = 0.95) -> np.ndarray:
    return rng.uniform(lo, hi, 3)


def _smooth_noise(rng: np.random.Generator, x: np.ndarray, y: np.ndarray, scale: float) -> np.ndarray:
    """A cheap band-limited noise field: a sum of random plane waves (values about [-1, 1]).

    Wave vectors have whole cycles per texture side, so the field tiles without seams (the
    table repeats its texture).
    """
    out = np.zeros(np.broadcast(x, y).shape)
    for _ in range(GRAIN_WAVES):
        k = np.round(rng.normal(0.0, scale, 2))
        if not k.any():
            k[rng.integers(2)] = 1.0
        out += np.sin(2 * math.pi * (k[0] * x + k[1] * y) + rng.uniform(0, 2 * math.pi))
    return out / math.sqrt(GRAIN_WAVES)


def table_texture(rng: np.random.Generator, kind: str, size: int = TABLE_TEXTURE_PX) -> np.ndarray:
    """A (size, size, 3) uint8 texture of the given kind with random colours."""
    y, x = np.mgrid[0:size, 0:size] / size
    if kind == "wood":
        light = np.array(WOOD_HUES[rng.integers(len(WOOD_HUES))]) * rng.uniform(0.85, 1.15)
        dark = light * rng.uniform(0.55, 0.8)
        stripes = int(rng.integers(12, 30))  # whole stripes per side: seamless tiling
        warp = _smooth_noise(rng, x, y, 1.5) * rng.uniform(0.1, 0.4)  # more reads as sand ripples
        grain = 0.5 + 0.5 * np.sin(2 * math.pi * (y * stripes + warp))
        grain = grain ** rng.uniform(1.0, 3.0)  # sharper late-wood lines
        # Fibres: per-row streaks along the grain (which runs along x) plus a little pixel noise.
        fibre = 0.05 * rng.standard_normal((size, 1)) + 0.02 * rng.standard_normal((size, size))
        t = np.clip(grain + fibre, 0, 1)[..., None]
        img = light * (1 - t) + dark * t
        if rng.random() < 0.5:
            img = img.transpose(1, 0, 2)
    elif kind == "checker":
        n = int(rng.integers(*CHECKER_SQUARES)) * 2  # even, so the pattern tiles seamlessly
        a, b = _random_colour(rng), _random_colour(rng)
        odd = ((np.floor(x * n) + np.floor(y * n)) % 2)[..., None]
        img = a * (1 - odd) + b * odd
    elif kind == "plain":
        img = np.broadcast_to(_random_colour(rng), (size, size, 3)) * (
            1 + 0.03 * rng.standard_normal((size, size, 1)))
    elif kind == "speckle":  # granite / terrazzo: flecks of a nearby tone, not a second random colour
        a = _random_colour(rng)
        b = np.clip(a + rng.normal(0.0, SPECKLE_TONE_STD, 3), 0, 1)
        t = (rng.random((size, size, 1)) < rng.uniform(0.05, 0.3)).astype(float)
        img = a * (1 - t) + b * t
    elif kind == "gradient":
        a, b = _random_colour(rng), _random_colour(rng)
        t = (0.5 + 0.5 * _smooth_noise(rng, x, y, 0.7))[..., None]
        img = a * (1 - t) + b * t
    else:
        raise ValueError(f"unknown table texture kind {kind!r}; expected one of {TABLE_TEXTURE_KINDS}")
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


def paint_texture(model, name: str, image: np.ndarray) -> None:
    """Overwrite the pixels of the compiled model's 2-D texture ``name`` with an RGB ``image``."""
    import mujoco

    tex_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, name)
    if tex_id < 0:
        raise KeyError(f"texture {name!r} is not in the model")
    h, w, c = int(model.tex_height[tex_id]), int(model.tex_width[tex_id]), int(model.tex_nchannel[tex_id])
    if image.shape[:2] != (h, w) or c < 3:
        raise ValueError(f"texture {name!r} is {h}x{w}x{c}, image is {image.shape}")
    adr = int(model.tex_adr[tex_id])
    pixels = model.tex_data[adr:adr + h * w * c].reshape(h, w, c)
    pixels[..., :3] = image
