"""The on-disk dataset format: paths, version, atomic writers and checked readers.

Layout (documented in docs/dataset.md)::

    DIR/manifest.json            format + generator version, seed, config, counts, split partitions,
                                 per-scene purpose, split membership and sha256 of every file
    DIR/annotations.jsonl        one line per scene: objects and valid grasps per (object, task)
    DIR/samples.jsonl            one line per sample: scene, kind, task, targets and split sides
    DIR/scenes/NNNNNN/rgb.png        8-bit RGB
    DIR/scenes/NNNNNN/depth.png      16-bit grey, depth in millimetres (0 = no reading)
    DIR/scenes/NNNNNN/instance.png   8-bit grey, object index + 1 (0 = table / background)
    DIR/scenes/NNNNNN/part.png       8-bit grey, index into ontology.parts + 1 (0 = none)
    DIR/scenes/NNNNNN/meta.json      the full scene record (camera, poses, every projected grasp with
                                     its flags) and the sha256 of the four images

Every write goes to a temporary file in the same directory and is moved into place with
``os.replace`` (:mod:`graspclip.fileio`), so a reader (or a resumed generator) never sees half a
file. Every read that fails raises :class:`DataError` naming the file. JSON is written with fixed
separators and key order so the same content always gives the same bytes.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..errors import DataError
from ..viz import png_bytes

FORMAT_VERSION = 1  # bump when a reader of the previous version could misread the files
GENERATOR_VERSION = "1.1"  # bump when the same seed would give different scenes or splits

MANIFEST = "manifest.json"
ANNOTATIONS = "annotations.jsonl"
SAMPLES = "samples.jsonl"
SCENES_DIR = "scenes"
SCENE_FILES = ("rgb.png", "depth.png", "instance.png", "part.png")
SCENE_META = "meta.json"
SCENE_ID_DIGITS = 6

DEPTH_SCALE_MM = 1000.0  # metres -> stored uint16 millimetres
DEPTH_MAX_MM = np.iinfo(np.uint16).max  # deeper readings saturate (the camera sees < 2 m anyway)
LABEL_OFFSET = 1  # segmentation -1 (none) is stored as 0, index k as k + 1
LABEL_MAX = np.iinfo(np.uint8).max
# zlib level 1: RGB encodes ~3x faster than the default 6 and, with PIL's filter choice at that
# level, is no larger; label and depth images are tiny at any level.
PNG_COMPRESS_LEVEL = 1


def scene_id(index: int) -> str:
    return f"{index:0{SCENE_ID_DIGITS}d}"


def scene_dir(root: str | os.PathLike, index: int) -> Path:
    return Path(root) / SCENES_DIR / scene_id(index)


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except FileNotFoundError:
        raise DataError(f"missing dataset file {path}") from None
    except OSError as exc:
        raise DataError(f"cannot read dataset file {path}: {exc}") from None
    return h.hexdigest()


# ---- encoding (bytes are produced in memory so they can be hashed before they are written) ----
def _png_bytes(image) -> bytes:
    # Fixed compression level and no metadata chunks: identical pixels give identical bytes.
    return png_bytes(image, compress_level=PNG_COMPRESS_LEVEL)


def encode_rgb(rgb: np.ndarray) -> bytes:
    from PIL import Image

    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    return _png_bytes(Image.fromarray(rgb, "RGB"))


def encode_depth(depth_m: np.ndarray) -> bytes:
    from PIL import Image

    depth = np.nan_to_num(np.asarray(depth_m, np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    mm = np.clip(np.rint(depth * DEPTH_SCALE_MM), 0, DEPTH_MAX_MM).astype(np.uint16)
    return _png_bytes(Image.fromarray(mm))  # mode I;16: a 16-bit grey PNG


def encode_labels(labels: np.ndarray) -> bytes:
    from PIL import Image

    stored = np.asarray(labels, np.int64) + LABEL_OFFSET
    if stored.min(initial=0) < 0 or stored.max(initial=0) > LABEL_MAX:
        raise ValueError(f"segmentation labels must lie in [-1, {LABEL_MAX - LABEL_OFFSET}]")
    return _png_bytes(Image.fromarray(stored.astype(np.uint8), "L"))


# ---- checked readers ------------------------------------------------------------------------
def read_bytes(path: str | os.PathLike, sha256: str | None = None) -> bytes:
    """The file's bytes; if ``sha256`` is given they must match it (else DataError naming the file)."""
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise DataError(f"missing dataset file {path}") from None
    except OSError as exc:
        raise DataError(f"cannot read dataset file {path}: {exc}") from None
    if sha256 is not None and sha256_bytes(data) != sha256:
        raise DataError(f"corrupt dataset file {path}: its sha256 does not match the manifest")
    return data


def read_json(path: str | os.PathLike, sha256: str | None = None) -> Any:
    data = read_bytes(path, sha256)
    try:
        return json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(f"corrupt dataset file {path}: not valid JSON ({exc})") from None


def read_jsonl(path: str | os.PathLike, sha256: str | None = None) -> Iterator[Any]:
    data = read_bytes(path, sha256)
    for lineno, line in enumerate(data.splitlines(), 1):
        if not line.strip():
            continue
        try:
            yield json.loads(line)
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise DataError(f"corrupt dataset file {path}, line {lineno}: not valid JSON ({exc})") from None


def _decode_png(path: str | os.PathLike, sha256: str | None) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    data = read_bytes(path, sha256)
    try:
        with Image.open(io.BytesIO(data)) as im:
            im.load()
            return np.array(im)
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise DataError(f"corrupt dataset file {path}: not a readable PNG ({exc})") from None


def read_rgb(path: str | os.PathLike, sha256: str | None = None) -> np.ndarray:
    rgb = _decode_png(path, sha256)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise DataError(f"corrupt dataset file {path}: expected an RGB image, got shape {rgb.shape}")
    return rgb


def read_depth(path: str | os.PathLike, sha256: str | None = None) -> np.ndarray:
    """Depth in metres, float32 (0 where the camera had no reading)."""
    mm = _decode_png(path, sha256)
    if mm.ndim != 2:
        raise DataError(f"corrupt dataset file {path}: expected a 16-bit grey image, got shape {mm.shape}")
    return (mm.astype(np.float32) / np.float32(DEPTH_SCALE_MM)).astype(np.float32)


def read_labels(path: str | os.PathLike, sha256: str | None = None) -> np.ndarray:
    """Segmentation as int16 with -1 for none (the in-memory convention of graspclip.scenes)."""
    stored = _decode_png(path, sha256)
    if stored.ndim != 2:
        raise DataError(f"corrupt dataset file {path}: expected a grey label image, got shape {stored.shape}")
    return stored.astype(np.int16) - LABEL_OFFSET


def read_manifest(root: str | os.PathLike, require_complete: bool = True, path: str | os.PathLike | None = None) -> dict:
    """The manifest (``root``'s, or the file ``path``), checked for format version and (by default) completeness."""
    path = Path(root) / MANIFEST if path is None else Path(path)
    if not Path(root).is_dir():
        raise DataError(f"dataset directory {root} does not exist")
    manifest = read_json(path)
    if not isinstance(manifest, dict) or "format_version" not in manifest:
        raise DataError(f"corrupt dataset file {path}: not a graspclip manifest (no format_version)")
    version = manifest["format_version"]
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise DataError(f"{path} has format version {version!r}, newer than this graspclip reads "
                        f"({FORMAT_VERSION}); upgrade graspclip")
    if require_complete and not manifest.get("complete", False):
        raise DataError(f"dataset {root} is incomplete ({path} says generation did not finish); "
                        f"rerun `graspclip data generate --out {root}` with the same options to resume")
    return manifest
