"""Decoding what a client uploads: images, depth images and calibrations, treated as data only.

Images are sniffed (PNG / JPEG only) and their size read from the header before any pixel is
decoded; depth is a 16-bit PNG or an ``.npy`` whose header is checked before
``numpy.load(allow_pickle=False)`` allocates anything; calibrations are YAML or JSON text
parsed without aliases. No value is ever interpreted as a path.
"""

from __future__ import annotations

import io
from typing import Any, Mapping

import numpy as np

from ..errors import GraspclipError
from ..images import MIN_IMAGE_SIDE, decode_image, image_header_size
from .errors import BAD_REQUEST, UNPROCESSABLE, UNSUPPORTED_MEDIA_TYPE, ApiError
from .limits import ServeLimits

IMAGE_FORMATS = {b"\x89PNG\r\n\x1a\n": "png", b"\xff\xd8\xff": "jpeg"}  # magic bytes -> format
NPY_MAGIC = b"\x93NUMPY"
DEPTH_NPY_DTYPES = ("uint16", "float32", "float64")  # raw depth; scaled by the calibration
DEPTH_PNG_DTYPES = ("uint16",)  # a 16-bit PNG (millimetres, typically); 8 bits cannot hold depth
NPY_MAX_HEADER_BYTES = 4096  # numpy's own default cap is 10000; real headers are ~128 bytes


def invalid(code: str, message: str, status: int = UNPROCESSABLE) -> ApiError:
    return ApiError(status, code, message)


# ---- images ---------------------------------------------------------------------------------------
def sniff(data: bytes) -> str | None:
    for magic, fmt in IMAGE_FORMATS.items():
        if data.startswith(magic):
            return fmt
    return None


def parse_image(data: bytes, limits: ServeLimits, name: str = "image") -> np.ndarray:
    if not data:
        raise invalid("invalid_image", f"{name} is empty", BAD_REQUEST)
    if sniff(data) is None:
        raise invalid("unsupported_media_type", f"{name} must be a PNG or JPEG image", UNSUPPORTED_MEDIA_TYPE)
    try:
        width, height = image_header_size(data, name)  # the header only: no pixel is decoded yet
    except GraspclipError as exc:
        raise invalid("invalid_image", str(exc), BAD_REQUEST) from None
    if max(width, height) > limits.max_image_side:
        raise invalid("image_too_large", f"{name} is {width}x{height} pixels; the largest side accepted is "
                                         f"{limits.max_image_side} (the model works at a few hundred pixels: "
                                         "downscale it first)")
    if min(width, height) < MIN_IMAGE_SIDE:
        raise invalid("image_too_small", f"{name} is {width}x{height} pixels, too small to hold a grasp; the "
                                         f"smallest side accepted is {MIN_IMAGE_SIDE}")
    try:
        return decode_image(data, name=name)
    except GraspclipError as exc:
        raise invalid("invalid_image", str(exc), BAD_REQUEST) from None


# ---- depth ----------------------------------------------------------------------------------------
def _npy_header(data: bytes, limits: ServeLimits) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from an .npy header, checked before numpy allocates anything."""
    from numpy.lib import format as npy

    fp = io.BytesIO(data)
    try:
        version = npy.read_magic(fp)
        read = npy.read_array_header_1_0 if version == (1, 0) else npy.read_array_header_2_0
        shape, _fortran, dtype = read(fp, max_header_size=NPY_MAX_HEADER_BYTES)
    except (ValueError, SyntaxError, TypeError) as exc:
        raise invalid("invalid_depth", f"depth is not a readable .npy file ({exc})", BAD_REQUEST) from None
    if dtype.name not in DEPTH_NPY_DTYPES or dtype.hasobject:
        raise invalid("invalid_depth", f"depth .npy must hold {', '.join(DEPTH_NPY_DTYPES)}, got {dtype}")
    if len(shape) != 2 or max(shape) > limits.max_image_side:
        raise invalid("invalid_depth", f"depth must be a 2-D (height, width) array with sides up to "
                                       f"{limits.max_image_side}, got shape {shape}")
    if int(np.prod(shape)) * dtype.itemsize > len(data) - fp.tell():
        raise invalid("invalid_depth", f"depth .npy header says {shape} {dtype} but the file is too short",
                      BAD_REQUEST)
    return shape, dtype


def parse_depth(data: bytes, image_shape: tuple[int, int], limits: ServeLimits) -> np.ndarray:
    """A raw depth image (H, W) of the same size as the image (``image_shape`` = (H, W))."""
    if not data:
        raise invalid("invalid_depth", "depth is empty", BAD_REQUEST)
    if data.startswith(NPY_MAGIC):
        _npy_header(data, limits)
        try:
            depth = np.load(io.BytesIO(data), allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise invalid("invalid_depth", f"depth is not a readable .npy file ({exc})", BAD_REQUEST) from None
    elif sniff(data) == "png":
        depth = parse_image(data, limits, name="depth")
        if depth.ndim != 2 or depth.dtype.name not in DEPTH_PNG_DTYPES:
            raise invalid("invalid_depth", f"a depth PNG must be single-channel 16-bit, got {depth.dtype} with "
                                           f"shape {depth.shape}")
    else:
        raise invalid("unsupported_media_type", "depth must be a 16-bit PNG or a .npy file (uint16, float32 or "
                                                "float64)", UNSUPPORTED_MEDIA_TYPE)
    if tuple(depth.shape) != tuple(image_shape):
        raise invalid("depth_shape_mismatch", f"depth is {depth.shape[1]}x{depth.shape[0]} pixels but the image is "
                                              f"{image_shape[1]}x{image_shape[0]}; they must be registered "
                                              "pixel for pixel")
    return depth


# ---- calibration ----------------------------------------------------------------------------------
def _no_alias_loader():
    import yaml

    class NoAliasLoader(yaml.SafeLoader):
        """safe_load without anchors/aliases: a few aliased lists expand to billions of entries."""

        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                raise yaml.YAMLError("YAML aliases (*name) are not accepted in a calibration")
            return super().compose_node(parent, index)

    return NoAliasLoader


def parse_calibration_text(value: Any, limits: ServeLimits) -> Mapping:
    """YAML or JSON text (or an already parsed JSON object) -> a mapping for the robot module."""
    import yaml

    if isinstance(value, Mapping):
        return value
    if isinstance(value, bytes):
        try:
            value = value.decode("utf-8")
        except UnicodeDecodeError:
            raise invalid("invalid_calibration", "calibration must be UTF-8 text") from None
    if not isinstance(value, str):
        raise invalid("invalid_calibration", f"calibration must be YAML/JSON text or an object, got "
                                             f"{type(value).__name__}")
    if len(value.encode("utf-8")) > limits.max_calibration_bytes:
        raise invalid("invalid_calibration", f"calibration is over {limits.max_calibration_bytes} bytes")
    try:
        data = yaml.load(value, Loader=_no_alias_loader())  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise invalid("invalid_calibration", f"calibration is not valid YAML/JSON ({exc})") from None
    except RecursionError:  # PyYAML composes nested lists recursively
        raise invalid("invalid_calibration", "calibration nests lists or mappings too deeply") from None
    except ValueError:  # an integer of thousands of digits: over Python's conversion limit
        raise invalid("invalid_calibration", "calibration holds a number too long to read") from None
    if not isinstance(data, Mapping):
        raise invalid("invalid_calibration", "calibration must be a mapping with camera, depth and gripper sections")
    return data
