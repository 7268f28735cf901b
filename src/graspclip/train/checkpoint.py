"""Resumable training checkpoints without pickle: safetensors for tensors, JSON for the rest.

RUN/checkpoint/ holds

    model.safetensors      the trainable weights and buffers (frozen encoders come from their packages)
    optimizer.safetensors  every tensor of the optimizer state, as ``state.<param index>.<name>``
    rng.safetensors        global random states (torch per rank, CUDA, numpy key words)
    state.json             step, epoch, position in the epoch, best validation, the optimizer's
                           param groups and scalars, the RNG scalars, the config

A checkpoint is written complete into RUN/checkpoint.tmp/ and then swapped in with os.replace
(:func:`replace_directory`), so RUN/checkpoint/ is always a whole checkpoint: the previous one, or
the new one. A crash in the middle of the swap leaves RUN/checkpoint.old/, which
:func:`find_checkpoint` falls back to.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from ..errors import GraspclipError
from ..fileio import fsync_dir, write_bytes_atomic, write_json_atomic

CHECKPOINT_DIR = "checkpoint"
TMP_SUFFIX = ".tmp"
OLD_SUFFIX = ".old"
MODEL_FILE = "model.safetensors"
OPTIMIZER_FILE = "optimizer.safetensors"
RNG_FILE = "rng.safetensors"
STATE_FILE = "state.json"
CHECKPOINT_FORMAT = 1
STATE_PREFIX = "state."


@dataclass
class TrainState:
    """Where a run is: ``step`` optimizer steps done; the next batch is batch ``epoch_batches`` of ``epoch``."""

    step: int = 0
    epoch: int = 0
    epoch_batches: int = 0
    world_size: int = 1
    best_success: float | None = None
    best_step: int | None = None


# ---- directories --------------------------------------------------------------------------
def fresh_directory(path: Path) -> Path:
    """An empty directory at ``path`` (a leftover from a crashed write is removed first)."""
    if path.exists():
        shutil.rmtree(path)
    path.mkdir(parents=True)
    return path


def replace_directory(tmp: Path, final: Path) -> None:
    """Move the complete directory ``tmp`` onto ``final``, never leaving ``final`` half written.

    os.replace cannot overwrite a non-empty directory, so the old one steps aside to
    ``final.old`` first and is deleted once the new one is in place.
    """
    old = final.with_name(final.name + OLD_SUFFIX)
    if old.exists():
        shutil.rmtree(old)
    if final.exists():
        os.replace(final, old)
    os.replace(tmp, final)
    fsync_dir(final.parent)
    if old.exists():
        shutil.rmtree(old)


def find_checkpoint(run_dir: Path) -> Path | None:
    for candidate in (run_dir / CHECKPOINT_DIR, run_dir / (CHECKPOINT_DIR + OLD_SUFFIX)):
        if (candidate / STATE_FILE).is_file():
            return candidate
    return None


# ---- tensors ------------------------------------------------------------------------------
def _save_tensors(path: Path, tensors: dict[str, torch.Tensor]) -> None:
    from safetensors.torch import save

    # clone: safetensors refuses tensors that share storage (tied weights, views of one buffer)
    write_bytes_atomic(path, save({k: v.detach().cpu().contiguous().clone() for k, v in tensors.items()}))


def _load_tensors(path: Path) -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    try:
        return load_file(str(path))
    except Exception as exc:  # OSError, or safetensors' own SafetensorError for a damaged file
        raise GraspclipError(f"checkpoint file {path} is unreadable: {exc}") from None


def trainable_state(model: nn.Module) -> dict[str, torch.Tensor]:
    """What training changes: the model's own ``trainable_state_dict`` if it has one, else every
    parameter that requires a gradient plus all buffers."""
    if hasattr(model, "trainable_state_dict"):
        return model.trainable_state_dict()
    frozen = {name for name, p in model.named_parameters() if not p.requires_grad}
    return {k: v for k, v in model.state_dict().items() if k not in frozen}


def load_trainable_state(model: nn.Module, state: dict[str, torch.Tensor], source: Path) -> None:
    expected = set(trainable_state(model))
    missing, unexpected = sorted(expected - set(state)), sorted(set(state) - expected)
    if missing or unexpected:
        raise GraspclipError(f"{source} does not fit this model: missing {missing[:5]}, unexpected {unexpected[:5]}")
    model.load_state_dict(state, strict=False)


def flatten_optimizer(state_dict: dict) -> tuple[dict[str, torch.Tensor], dict]:
    """torch optimizer state -> (tensors, JSON): per-parameter tensors by name, everything else as JSON."""
    tensors: dict[str, torch.Tensor] = {}
    scalars: dict[str, dict[str, Any]] = {}
    for index, entry in state_dict["state"].items():
        for name, value in entry.items():
            if torch.is_tensor(value):
                tensors[f"{STATE_PREFIX}{index}.{name}"] = value
            else:
                scalars.setdefault(str(index), {})[name] = value
    return tensors, {"param_groups": state_dict["param_groups"], "scalars": scalars}


def unflatten_optimizer(tensors: dict[str, torch.Tensor], meta: dict, live: dict) -> dict:
    """The inverse of :func:`flatten_optimizer`. JSON has no tuples, so values that are tuples in
    the live optimizer's param groups (Adam's betas) become tuples again."""
    state: dict[int, dict[str, Any]] = {}
    for key, value in tensors.items():
        _, index, name = key.split(".", 2)
        state.setdefault(int(index), {})[name] = value
    for index, entry in meta["scalars"].items():
        state.setdefault(int(index), {}).update(entry)
    groups = []
    for saved, current in zip(meta["param_groups"], live["param_groups"]):
        groups.append({k: tuple(v) if isinstance(current.get(k), tuple) else v for k, v in saved.items()})
    if len(groups) != len(live["param_groups"]):
        raise GraspclipError("checkpoint optimizer has a different number of parameter groups")
    return {"state": state, "param_groups": groups}


def read_state(path: Path) -> dict:
    try:
        return json.loads((path / STATE_FILE).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise GraspclipError(f"checkpoint file {path / STATE_FILE} is unreadable: {exc}") from None


# ---- save / load --------------------------------------------------------------------------
def save_checkpoint(run_dir: Path, model: nn.Module, optimizer: torch.optim.Optimizer, state: TrainState,
                    rng: tuple[dict[str, torch.Tensor], dict], config: dict) -> Path:
    final = run_dir / CHECKPOINT_DIR
    tmp = fresh_directory(run_dir / (CHECKPOINT_DIR + TMP_SUFFIX))
    _save_tensors(tmp / MODEL_FILE, trainable_state(model))
    opt_tensors, opt_meta = flatten_optimizer(optimizer.state_dict())
    _save_tensors(tmp / OPTIMIZER_FILE, opt_tensors)
    rng_tensors, rng_scalars = rng
    _save_tensors(tmp / RNG_FILE, rng_tensors)
    write_json_atomic(tmp / STATE_FILE, {"format": CHECKPOINT_FORMAT, "train": asdict(state), "optimizer": opt_meta,
                                         "rng": rng_scalars, "config": config})
    fsync_dir(tmp)
    replace_directory(tmp, final)
    return final


def load_checkpoint(path: Path, model: nn.Module, optimizer: torch.optim.Optimizer
                    ) -> tuple[TrainState, tuple[dict[str, torch.Tensor], dict]]:
    """Load weights and optimizer state in place; returns the train state and the saved RNG state."""
    meta = read_state(path)
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise GraspclipError(f"{path / STATE_FILE} has checkpoint format {meta.get('format')!r}; "
                             f"this graspclip reads format {CHECKPOINT_FORMAT}")
    load_trainable_state(model, _load_tensors(path / MODEL_FILE), path / MODEL_FILE)
    opt_state = unflatten_optimizer(_load_tensors(path / OPTIMIZER_FILE), meta["optimizer"], optimizer.state_dict())
    try:
        optimizer.load_state_dict(opt_state)
    except (ValueError, KeyError) as exc:
        raise GraspclipError(f"{path / OPTIMIZER_FILE} does not fit this model's optimizer: {exc}") from None
    return TrainState(**meta["train"]), (_load_tensors(path / RNG_FILE), meta["rng"])
