"""Atomic file writes for model directories (through :mod:`graspclip.fileio`): a crash or a full
disk never leaves a half-written config or weights file."""

from __future__ import annotations

from pathlib import Path

import torch

from ..fileio import atomic_write, write_bytes_atomic, write_text_atomic  # noqa: F401 (re-exported)


def save_safetensors_atomic(tensors: dict[str, torch.Tensor], path: Path, metadata: dict[str, str]) -> None:
    # Serialized in memory, not with save_file: safetensors' save_file creates its file 0600.
    from safetensors.torch import save

    tensors = {k: v.detach().cpu().contiguous() for k, v in tensors.items()}
    write_bytes_atomic(path, save(tensors, metadata=metadata), fsync=False)
