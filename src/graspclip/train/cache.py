"""Frozen-encoder features cached on disk, so repeated runs and ablations pay for the encoders once.

The encoders are frozen, so an image's visual features depend only on the encoder (its name,
options, preset, input size and weights) and on the preprocessed pixels; an instruction's text
features only on the encoder and the string. Each is stored as one safetensors file named by the
sha256 of exactly those inputs::

    CACHE/<encoder identity[:16]>/identity.json            what the identity hashes (for humans)
    CACHE/<encoder identity[:16]>/visual/ab/abcdef....safetensors   low, mid, high   (1, C, h, w)
    CACHE/<encoder identity[:16]>/text/12/123456....safetensors     sentence, tokens, mask (1, T)

Content keys make the cache safe to share between runs, splits, processes and DDP ranks (files are
written atomically, and two writers of one key write the same bytes), and impossible to read
stale: changed pixels or weights give a different key. Delete the directory to reclaim the space.

Augmentation: an augmented image is a new image that is seen about once, so caching it would only
fill the disk. With augmentation on, visual features are computed on the fly (``cache_visual=False``)
while text features stay cached (augmentation never changes the instruction).
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import torch
from torch import nn

from ..errors import GraspclipError
from ..fileio import write_bytes_atomic
from ..models.features import TextFeatures, VisualFeatures

CACHE_FORMAT = 1  # bump when the stored layout changes: old entries then simply stop matching
CACHE_ENV = "GRASPCLIP_FEATURE_CACHE"
IDENTITY_CHARS = 16  # directory name: a prefix of the identity is plenty to keep encoders apart
MEMORY_BUDGET_BYTES = 1 << 30  # features also kept in RAM up to this much (small datasets fit whole)
VISUAL_FIELDS = ("low", "mid", "high")
TEXT_FIELDS = ("sentence", "tokens", "mask")


def default_cache_dir() -> Path:
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join("~", ".cache")
    return Path(base).expanduser() / "graspclip" / "features"


def _write(path: Path, data: bytes) -> None:
    """Atomic (temporary file + os.replace) but not fsynced: after a power loss a cache file may be
    damaged, and a damaged file is recomputed; syncing every file would cost more than it saves."""
    write_bytes_atomic(path, data, fsync=False)  # ordinary mode: a --cache directory may be shared by a team


def _tensor_bytes(t: torch.Tensor) -> memoryview:
    """The raw bytes of a tensor, whatever its dtype (bfloat16 has no numpy twin, uint8 does)."""
    return t.detach().cpu().contiguous().reshape(-1).view(torch.uint8).numpy().data


def weights_fingerprint(module: nn.Module) -> str:
    h = hashlib.sha256()
    for name, t in module.state_dict().items():
        h.update(f"{name}:{t.dtype}:{tuple(t.shape)};".encode())
        h.update(_tensor_bytes(t))
    return h.hexdigest()


def encoder_identity(model: nn.Module) -> dict:
    """Everything the frozen encoder's outputs depend on (except the input itself)."""
    if hasattr(model, "feature_identity"):  # models with other encoders can say it themselves
        return dict(model.feature_identity())
    config, encoder = getattr(model, "config", None), getattr(model, "encoder", None)
    if config is None or encoder is None:
        raise GraspclipError(f"{type(model).__name__} has no .config/.encoder (or feature_identity()), so its "
                             "features cannot be cached; train with --no-cache")
    return {"format": CACHE_FORMAT, "encoder": config.encoder, "encoder_options": config.encoder_options,
            "preset": config.preset, "input_size": config.input_size, "weights": weights_fingerprint(encoder)}


@dataclass
class CacheStats:
    hits: int = 0  # served from RAM or disk
    misses: int = 0  # computed by the encoder (and stored when caching)
    corrupt: int = 0  # unreadable files, recomputed and rewritten


class FeatureCache:
    """``visual(images)`` and ``text(instructions)``: the model's frozen features, cached when enabled."""

    def __init__(self, model: nn.Module, root: str | os.PathLike | None = None, cache_visual: bool = True,
                 cache_text: bool = True, memory_budget: int = MEMORY_BUDGET_BYTES) -> None:
        self.model = model
        self.cache_visual, self.cache_text = cache_visual, cache_text
        self.stats = {"visual": CacheStats(), "text": CacheStats()}
        self._memory: dict[str, dict[str, torch.Tensor]] = {}
        self._memory_bytes, self._memory_budget = 0, memory_budget
        self.root: Path | None = None
        if cache_visual or cache_text:
            identity = encoder_identity(model)
            blob = json.dumps(identity, sort_keys=True).encode()
            self._identity = hashlib.sha256(blob).hexdigest()
            self.root = Path(root).expanduser() if root else default_cache_dir()
            self.root = self.root / self._identity[:IDENTITY_CHARS]
            if not (self.root / "identity.json").is_file():
                _write(self.root / "identity.json", json.dumps(identity, indent=2, sort_keys=True).encode())

    # ---- public ---------------------------------------------------------------------------
    def visual(self, images: torch.Tensor) -> VisualFeatures:
        """(B, 3, H, W) preprocessed images -> VisualFeatures on the model's device."""
        if not self.cache_visual:
            return self.model.encode_visual(images)
        keys = [self._key("visual", _image_signature(img), _tensor_bytes(img)) for img in images]

        def compute(indices: list[int]) -> list[dict[str, torch.Tensor]]:
            feats = self.model.encode_visual(images[indices]).to("cpu")
            return [{name: getattr(feats, name)[i:i + 1] for name in VISUAL_FIELDS} for i in range(len(indices))]

        rows = self._lookup("visual", keys, compute)
        return VisualFeatures.cat([VisualFeatures(**r) for r in rows]).to(self._device())

    def text(self, instructions: Sequence[str]) -> TextFeatures:
        instructions = list(instructions)
        if not self.cache_text:
            return self.model.encode_text(instructions)
        keys = [self._key("text", b"utf-8", text.encode("utf-8")) for text in instructions]

        def compute(indices: list[int]) -> list[dict[str, torch.Tensor]]:
            feats = self.model.encode_text([instructions[i] for i in indices]).to("cpu")
            return [{name: getattr(row, name) for name in TEXT_FIELDS} for row in feats.rows()]

        rows = self._lookup("text", keys, compute)
        return TextFeatures.cat([TextFeatures(**r) for r in rows]).to(self._device())

    # ---- internals ------------------------------------------------------------------------
    def _device(self) -> torch.device:
        return next((p.device for p in self.model.parameters()), torch.device("cpu"))

    def _key(self, kind: str, signature: bytes, payload: memoryview | bytes) -> str:
        h = hashlib.sha256(self._identity.encode())
        h.update(kind.encode() + b"\0" + signature + b"\0")
        h.update(payload)
        return h.hexdigest()

    def _path(self, kind: str, key: str) -> Path:
        return self.root / kind / key[:2] / f"{key}.safetensors"

    def _lookup(self, kind: str, keys: list[str], compute) -> list[dict[str, torch.Tensor]]:
        """Rows for ``keys`` from RAM, then disk; the rest computed in one encoder batch and stored.

        A key that occurs twice in one batch is computed once.
        """
        from safetensors.torch import load_file, save

        stats = self.stats[kind]
        found: dict[str, dict[str, torch.Tensor]] = {}
        for key in dict.fromkeys(keys):
            row = self._memory.get(key)
            path = self._path(kind, key)
            if row is None and path.is_file():
                try:
                    row = load_file(str(path))
                except Exception as exc:  # damaged by hand, or by a power loss before it reached the disk
                    warnings.warn(f"feature cache file {path} is unreadable ({exc}); recomputing it")
                    stats.corrupt += 1
                else:
                    self._remember(key, row)
            if row is not None:
                found[key] = row
        missing = [k for k in dict.fromkeys(keys) if k not in found]
        stats.hits += len(keys) - sum(keys.count(k) for k in missing)
        stats.misses += sum(keys.count(k) for k in missing)
        if missing:
            first = [keys.index(k) for k in missing]
            for key, row in zip(missing, compute(first)):
                row = {name: t.contiguous().clone() for name, t in row.items()}
                _write(self._path(kind, key), save(row))
                self._remember(key, row)
                found[key] = row
        return [found[k] for k in keys]

    def _remember(self, key: str, row: dict[str, torch.Tensor]) -> None:
        size = sum(t.numel() * t.element_size() for t in row.values())
        if self._memory_bytes + size <= self._memory_budget:
            self._memory[key] = row
            self._memory_bytes += size


def _image_signature(image: torch.Tensor) -> bytes:
    return f"{tuple(image.shape)}:{image.dtype}".encode()
