"""Reading user images from files or bytes, with errors that say what is wrong.

Decoding lives here; converting pixel formats (grayscale, RGBA, 16-bit) to the model's RGB input
is the model's ``preprocess``.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from .errors import GraspclipError
from .fileio import atomic_write

MAX_IMAGE_SIDE = 8192  # larger images are refused rather than resized: likely a mistake or an attack
MAX_IMAGE_PIXELS = MAX_IMAGE_SIDE * MAX_IMAGE_SIDE


def _check_size(width: int, height: int, name: str) -> None:
    if width == 0 or height == 0:
        raise GraspclipError(f"{name}: image is empty ({width}x{height} pixels)")
    if max(width, height) > MAX_IMAGE_SIDE:
        raise GraspclipError(f"{name}: image is {width}x{height} pixels; the largest side accepted is "
                             f"{MAX_IMAGE_SIDE}")


def decode_image(data: bytes, name: str = "image") -> np.ndarray:
    """Decode PNG/JPEG/... bytes into an array as stored (H, W[, C]), any dtype PIL yields."""
    if not data:
        raise GraspclipError(f"{name}: file is empty")
    try:
        with Image.open(io.BytesIO(data)) as im:
            _check_size(im.width, im.height, name)  # before decoding the pixels: cheap and bomb-safe
            im.load()
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                return np.asarray(im, dtype=np.int64).astype(np.uint16 if im.mode.startswith("I;16") else np.int32)
            if im.mode == "P":
                im = im.convert("RGBA" if "transparency" in im.info else "RGB")
            return np.asarray(im)
    except GraspclipError:
        raise
    except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError) as exc:
        raise GraspclipError(f"{name}: not a readable image ({exc})") from None


def load_image(path: str | os.PathLike) -> np.ndarray:
    """Read an image file; see :func:`decode_image`."""
    p = Path(path)
    if not p.is_file():
        raise GraspclipError(f"{p}: no such image file")
    return decode_image(p.read_bytes(), name=str(p))


def save_png_atomic(image: Image.Image | np.ndarray, path: str | os.PathLike) -> Path:
    """Write a PNG via a temporary file and an atomic rename: a crash never leaves half a file."""
    p = Path(path)
    if p.parent and not p.parent.exists():
        raise GraspclipError(f"{p}: folder {p.parent} does not exist")
    pil = image if isinstance(image, Image.Image) else Image.fromarray(np.asarray(image))
    return atomic_write(p, lambda tmp: pil.save(tmp, format="PNG"))
