"""The torch-free inference core: user image -> the network's square input, its output maps ->
ranked grasps in the original image's pixels, and the grasp JSON. numpy, scipy and PIL only, so
``GraspCLIP`` (PyTorch), ``OnnxGraspModel`` (ONNX Runtime), the dataset and the service all share
it and give the same grasps for the same maps.

``to_rgb_uint8`` accepts numpy arrays and PIL images (not paths: open files yourself) and
normalises them to (H, W, 3) uint8; it warns where the conversion loses information (alpha,
16-bit depth). ``letterbox`` resizes keeping the aspect ratio and pads to a square, returning a
``LetterboxTransform`` so predicted grasps come back in the *original* image's pixels.
``decode_grasps`` turns one image's maps into those grasps (never on the padding);
``grasps_json`` is the documented output of `graspclip predict --json` and the service;
``is_blank`` the instruction test both apply; ``crops_at`` the second look's crops.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import GraspclipError
from .grasp import Grasp
from .images import MAX_IMAGE_SIDE  # one limit for the CLI, the service and the model
from .maps import GraspMapCodec

PAD_VALUE = 128  # neutral grey: about zero after either encoder's normalisation
UINT16_TO_UINT8 = 257.0  # 65535 / 255
OPAQUE = 255


def _from_pil(image) -> np.ndarray:
    # Modes numpy reads directly (8/16/32-bit grey, RGB, RGBA, LA, float); others (palette,
    # bilevel, CMYK, YCbCr, ...) go through PIL's own RGB(A) conversion.
    if image.mode not in ("L", "LA", "RGB", "RGBA", "I", "F") and not image.mode.startswith("I;16"):
        image = image.convert("RGBA" if "transparency" in image.info else "RGB")
    return np.asarray(image)


def _to_uint8(arr: np.ndarray) -> np.ndarray:
    if arr.dtype == np.uint8:
        return arr
    if arr.dtype == bool:
        return arr.astype(np.uint8) * 255
    if np.issubdtype(arr.dtype, np.floating):
        if not np.all(np.isfinite(arr)):
            raise GraspclipError("image contains NaN or infinite values")
        lo, hi = float(arr.min()), float(arr.max())
        if lo < 0 or hi > 255:
            raise GraspclipError(f"float image values must be in [0, 1] or [0, 255], got [{lo:g}, {hi:g}]")
        # 8 bits is what both encoders were trained on; floats in [0, 1] are scaled to it.
        return np.round(arr * (255.0 if hi <= 1.0 else 1.0)).astype(np.uint8)
    if np.issubdtype(arr.dtype, np.integer):
        lo, hi = int(arr.min()), int(arr.max())
        if lo < 0 or hi > np.iinfo(np.uint16).max:
            raise GraspclipError(f"integer image values must be in [0, 65535], got [{lo}, {hi}]")
        if arr.dtype.itemsize == 1 or (arr.dtype != np.uint16 and hi <= 255):
            return arr.astype(np.uint8)
        warnings.warn(f"{arr.dtype} image reduced to 8 bits per channel (value / 257); a sensor image using "
                      f"fewer than 16 bits (max here {hi}) will look dark; rescale it first if so", stacklevel=4)
        return np.round(arr / UINT16_TO_UINT8).astype(np.uint8)
    raise GraspclipError(f"unsupported image dtype {arr.dtype}")


def to_rgb_uint8(image) -> np.ndarray:
    """(H, W, 3) uint8 RGB from a numpy array ((H, W), (H, W, 1|2|3|4); uint8/16, float, bool) or PIL image."""
    if isinstance(image, (str, bytes, os.PathLike)):
        raise GraspclipError("pass the image itself (a numpy array or PIL image), not a path: "
                             "e.g. numpy.asarray(PIL.Image.open(path))")
    try:
        from PIL import Image
    except ImportError:  # pillow is a dependency; only arrays work without it
        Image = None
    if Image is not None and isinstance(image, Image.Image):
        arr = _from_pil(image)
    elif isinstance(image, np.ndarray):
        arr = image
    else:
        raise GraspclipError(f"image must be a numpy array or a PIL image, got {type(image).__name__}")
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (1, 2, 3, 4)):
        raise GraspclipError(f"image must be (H, W) or (H, W, C) with C in 1..4, got shape {arr.shape}")
    h, w = arr.shape[:2]
    if h == 0 or w == 0:
        raise GraspclipError(f"image is empty (shape {arr.shape})")
    if max(h, w) > MAX_IMAGE_SIDE:
        raise GraspclipError(f"image of {w}x{h} px is too large (sides up to {MAX_IMAGE_SIDE}); downscale it first")
    arr = _to_uint8(arr)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.shape[2] in (2, 4):  # grey + alpha, RGB + alpha
        if (arr[:, :, -1] < OPAQUE).any():
            warnings.warn("image has transparent pixels; the alpha channel is dropped", stacklevel=3)
        arr = arr[:, :, :-1]
    if arr.shape[2] == 1:  # grey -> RGB is lossless, so no warning
        arr = np.repeat(arr, 3, axis=2)
    return np.ascontiguousarray(arr)


@dataclass(frozen=True)
class LetterboxTransform:
    """Original image -> square input: scale by ``scale``, then shift by ``offset`` = (x, y).

    ``region`` = (x0, y0, w, h) is where the image lies in the input; the rest is padding.
    """

    original_size: tuple[int, int]  # (H, W)
    input_size: int
    scale: float
    offset: tuple[int, int]
    region: tuple[int, int, int, int]

    def to_input(self, grasp: Grasp) -> Grasp:
        return grasp.scaled(self.scale).translated(*self.offset)

    def to_original(self, grasp: Grasp) -> Grasp:
        return grasp.translated(-self.offset[0], -self.offset[1]).scaled(1.0 / self.scale)

    def valid_mask(self, map_size: int) -> np.ndarray:
        """(map_size, map_size) bool: map pixels whose centre falls on the image, not the padding."""
        centres = (np.arange(map_size) + 0.5) * (self.input_size / map_size)
        x0, y0, w, h = self.region
        cols = (centres >= x0) & (centres < x0 + w)
        rows = (centres >= y0) & (centres < y0 + h)
        return rows[:, None] & cols[None, :]

    def map_to_original(self, values: np.ndarray) -> np.ndarray:
        """A square (m, m) map over the letterboxed input -> (H, W) over the original image."""
        from PIL import Image

        m = values.shape[0]
        k = m / self.input_size
        x0, y0, w, h = self.region
        crop = Image.fromarray(np.asarray(values, np.float32)).crop((x0 * k, y0 * k, (x0 + w) * k, (y0 + h) * k))
        height, width = self.original_size
        return np.asarray(crop.resize((width, height), Image.BILINEAR), np.float32)


def letterbox(rgb: np.ndarray, size: int) -> tuple[np.ndarray, LetterboxTransform]:
    """Resize (H, W, 3) uint8 to fit ``size`` x ``size`` keeping its aspect, centred on grey padding."""
    from PIL import Image

    h, w = rgb.shape[:2]
    scale = size / max(h, w)
    nw, nh = max(1, round(w * scale)), max(1, round(h * scale))
    if (nw, nh) != (w, h):
        rgb = np.asarray(Image.fromarray(rgb).resize((nw, nh), Image.BILINEAR))
    canvas = np.full((size, size, 3), PAD_VALUE, np.uint8)
    ox, oy = (size - nw) // 2, (size - nh) // 2
    canvas[oy:oy + nh, ox:ox + nw] = rgb
    return canvas, LetterboxTransform((h, w), size, scale, (ox, oy), (ox, oy, nw, nh))


def crop_at(rgb: np.ndarray, x: float, y: float, side: int) -> np.ndarray:
    """The (side, side, 3) square of ``rgb`` centred on (x, y), grey beyond the image's edge."""
    x0, y0 = int(round(x - side / 2)), int(round(y - side / 2))
    out = np.full((side, side, 3), PAD_VALUE, np.uint8)
    h, w = rgb.shape[:2]
    sy, sx, ey, ex = max(0, y0), max(0, x0), min(h, y0 + side), min(w, x0 + side)
    if ey > sy and ex > sx:
        out[sy - y0:ey - y0, sx - x0:ex - x0] = rgb[sy:ey, sx:ex]
    return out


def crops_at(rgb: np.ndarray, points: np.ndarray, side: int, size: int) -> np.ndarray:
    """(N, size, size, 3) uint8: the ``side``-pixel squares centred on ``points`` (N, 2), resized
    bilinearly: what a model's second look sees (``graspclip.models.second_look``)."""
    from PIL import Image

    return np.stack([np.asarray(Image.fromarray(crop_at(rgb, x, y, side)).resize((size, size), Image.BILINEAR))
                     for x, y in points]) if len(points) else np.zeros((0, size, size, 3), np.uint8)


class AngleAtPeaks:
    """A 1x1 angle head's (num_bins, h, w) logits, computed only where they are read
    (``angle[:, r, c]``, as ``GraspMapCodec.decode`` reads them at its peaks) from the decoder's
    (C, h, w) features and the head's (num_bins, C) weight and (num_bins,) bias."""

    def __init__(self, features: np.ndarray, weight: np.ndarray, bias: np.ndarray):
        self.features, self.weight, self.bias = features, weight, bias
        self.shape = (weight.shape[0], *features.shape[1:])

    def __getitem__(self, key) -> np.ndarray:
        bins, r, c = key
        if bins != slice(None) or not isinstance(r, (int, np.integer)) or not isinstance(c, (int, np.integer)):
            raise TypeError("AngleAtPeaks is read one pixel at a time: angle[:, r, c]")
        return self.weight @ self.features[:, r, c] + self.bias


def sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def decode_grasps(codec: GraspMapCodec, transform: LetterboxTransform, quality: np.ndarray, angle: np.ndarray,
                  width: np.ndarray, top_k: int = 1, return_maps: bool = False):
    """One image's output maps -> grasps best first in its original pixels (and, with
    ``return_maps``, the maps in the letterboxed input frame at map resolution).

    ``quality`` (m, m) and ``width`` (m, m) probabilities, ``angle`` (num_bins, m, m) logits (the
    codec smooths their probabilities at the peaks). The heads' sigmoids are the caller's, so each
    runtime's own activation reaches the codec unchanged.
    """
    valid = transform.valid_mask(quality.shape[0])
    q = np.where(valid, quality, 0.0)  # never place a grasp on the letterbox padding
    size = (transform.input_size, transform.input_size)
    grasps = [transform.to_original(g) for g in codec.decode(q, angle, width, size, top_k)]
    if not return_maps:
        return grasps
    return grasps, {"quality": q.astype(np.float32), "angle": sigmoid(angle), "width": width, "valid": valid}


def grasps_json(grasps) -> dict:
    """The documented output: {"grasps": [{x, y, theta, width, height, score}, ...]}, best first."""
    return {"grasps": [{"x": g.x, "y": g.y, "theta": g.theta, "width": g.width, "height": g.height,
                        "score": g.score} for g in grasps]}


def is_blank(text: str) -> bool:
    """True when an instruction has nothing to read: only spaces, control or format characters
    (a NUL-filled string is as empty as a blank one). The CLI and the service share this test."""
    return not any(c.isprintable() and not c.isspace() for c in text)
