"""Reading source files with errors that name the file and the line (shared by every importer)."""

from __future__ import annotations

import math
import os
from pathlib import Path, PurePosixPath
from typing import Sequence

import numpy as np

from ...errors import DataError, GraspclipError
from ...grasp import Grasp


def where(path: str | os.PathLike, line: int | None = None) -> str:
    """``path:line``, the prefix of every parse error."""
    return f"{path}:{line}" if line is not None else str(path)


def read_bytes(path: Path) -> bytes:
    """The file's bytes; DataError naming it if it is missing or unreadable."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise DataError(f"missing source file {path}") from None
    except OSError as exc:
        raise DataError(f"cannot read source file {path}: {exc}") from None


def read_lines(path: Path) -> list[str]:
    """The file's lines (without newlines); DataError if it is missing, unreadable or not text."""
    data = read_bytes(path)
    try:
        return data.decode("utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise DataError(f"{path}: not a text file ({exc})") from None


def parse_numbers(path: Path, lineno: int, text: str, names: Sequence[str], sep: str | None = None,
                  allow_nan: bool = False) -> list[float]:
    """The line's fields as floats, exactly ``len(names)`` of them (``names`` say what was expected)."""
    fields = text.split(sep) if sep else text.split()
    if sep:
        fields = [f.strip() for f in fields]
    layout = (sep or " ").join(names)
    if len(fields) != len(names):
        raise DataError(f"{where(path, lineno)}: expected {len(names)} fields '{layout}', got {len(fields)}: {text!r}")
    try:
        values = [float(f) for f in fields]
    except ValueError:
        raise DataError(f"{where(path, lineno)}: expected numbers '{layout}', got {text!r}") from None
    if not allow_nan and not all(math.isfinite(v) for v in values):
        raise DataError(f"{where(path, lineno)}: '{layout}' must be finite numbers, got {text!r}")
    return values


def grasp_from_corners(corners, place: str) -> Grasp:
    """Grasp.from_corners (Cornell order) with errors naming ``place``."""
    try:
        return Grasp.from_corners(corners)
    except ValueError as exc:
        raise DataError(f"{place}: {exc}") from None


def _decode(path: Path) -> np.ndarray:
    from ...images import decode_image

    data = read_bytes(path)
    try:
        return decode_image(data, name=str(path))
    except GraspclipError as exc:  # decode_image's message already names the file
        raise DataError(str(exc)) from None


def load_rgb(path: Path) -> np.ndarray:
    """An 8-bit colour image as (H, W, 3) uint8; grey is replicated, an alpha channel dropped."""
    image = _decode(path)
    if image.dtype != np.uint8:
        raise DataError(f"{path}: expected an 8-bit colour image, got {image.dtype} pixels")
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise DataError(f"{path}: expected an RGB image, got shape {image.shape}")
    return np.ascontiguousarray(image[:, :, :3])


def load_grey(path: Path, kinds: str, what: str) -> np.ndarray:
    """A single-channel image whose dtype kind is in ``kinds`` ("f" float, "u" unsigned, "b" bool)."""
    image = _decode(path)
    if image.ndim != 2 or image.dtype.kind not in kinds:
        raise DataError(f"{path}: expected {what}, got shape {image.shape} of {image.dtype}")
    return image


def check_shape(path: Path, array: np.ndarray, shape: tuple[int, int], against: Path) -> None:
    if array.shape[:2] != shape:
        raise DataError(f"{path}: size {array.shape[1]}x{array.shape[0]} differs from the image {against} "
                        f"({shape[1]}x{shape[0]})")


def relative_path(text: str, place: str) -> PurePosixPath:
    """A dataset-relative path from a source file, refusing absolute paths and '..' (never leave SRC)."""
    p = PurePosixPath(text.strip())
    if not text.strip() or p.is_absolute() or ".." in p.parts:
        raise DataError(f"{place}: {text!r} is not a relative path inside the dataset")
    return p


def bbox_of(points: np.ndarray, shape: tuple[int, int]) -> tuple[float, float, float, float] | None:
    """(x0, y0, x1, y1) of ``points`` (N, 2), clipped to the image; None when there are none."""
    if len(points) == 0:
        return None
    h, w = shape
    x0, y0 = np.clip(points.min(axis=0), 0, [w, h])
    x1, y1 = np.clip(points.max(axis=0), 0, [w, h])
    return float(x0), float(y0), float(x1), float(y1)


def bbox_of_mask(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """(x0, y0, x1, y1) of the mask's pixels, x1 / y1 exclusive (as graspclip.scenes)."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)


def grasp_problem(grasp: Grasp, shape: tuple[int, int]) -> str | None:
    """Why a grasp cannot be ground truth on an image of ``shape`` (H, W), or None.

    A rectangle must have an opening and a jaw (four identical corners have neither), its centre
    must lie on the image (a source line of 99999;-5000 on a 1024-px image is a typo, not a
    grasp), and neither side may be longer than the image's diagonal (a corner at 1e300).
    """
    h, w = shape
    values = (grasp.x, grasp.y, grasp.theta, grasp.width, grasp.height)
    if not all(math.isfinite(v) for v in values):
        return "the rectangle is not finite"
    if grasp.width <= 0 or grasp.height <= 0:
        return (f"the rectangle has no area (opening {grasp.width:g} px, jaw {grasp.height:g} px): "
                "its corners coincide or are collinear")
    if not (0 <= grasp.x <= w and 0 <= grasp.y <= h):
        return f"its centre ({grasp.x:g}, {grasp.y:g}) lies outside the {w}x{h} image"
    diagonal = math.hypot(w, h)
    if max(grasp.width, grasp.height) > diagonal:
        return (f"it is {grasp.width:g} x {grasp.height:g} px, larger than the {w}x{h} image "
                f"(diagonal {diagonal:.0f} px)")
    return None
