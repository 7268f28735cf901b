"""The global random states (torch, CUDA, numpy, Python) as tensors + JSON, for exact resume.

A state is split in two so a checkpoint never needs pickle: byte and integer arrays go into a
safetensors file, the few scalars into JSON.
"""

from __future__ import annotations

import contextlib
import random
from typing import Iterator

import numpy as np
import torch

RngTensors = dict[str, torch.Tensor]
RngScalars = dict
PER_PROCESS = ("torch", "cuda")  # the streams each DDP rank has its own copy of (dropout draws)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)  # numpy's legacy seed must fit in 32 bits
    torch.manual_seed(seed)


def capture_rng() -> tuple[RngTensors, RngScalars]:
    tensors: RngTensors = {"torch": torch.get_rng_state()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        tensors["cuda"] = torch.cuda.get_rng_state()  # this process's device only (one GPU per rank)
    kind, keys, pos, has_gauss, cached_gaussian = np.random.get_state()
    tensors["numpy"] = torch.from_numpy(keys.astype(np.int64))  # uint32 words, widened losslessly
    version, py_state, gauss_next = random.getstate()
    scalars = {"numpy": {"kind": kind, "pos": int(pos), "has_gauss": int(has_gauss),
                         "cached_gaussian": float(cached_gaussian)},
               "python": {"version": version, "state": list(py_state), "gauss_next": gauss_next}}
    return tensors, scalars


def restore_rng(tensors: RngTensors, scalars: RngScalars) -> None:
    torch.set_rng_state(tensors["torch"].to(torch.uint8))
    if "cuda" in tensors and torch.cuda.is_available():
        torch.cuda.set_rng_state(tensors["cuda"].to(torch.uint8))
    n = scalars["numpy"]
    np.random.set_state((n["kind"], tensors["numpy"].numpy().astype(np.uint32), n["pos"], n["has_gauss"],
                         n["cached_gaussian"]))
    p = scalars["python"]
    random.setstate((p["version"], tuple(p["state"]), p["gauss_next"]))


@contextlib.contextmanager
def preserved_rng() -> Iterator[None]:
    """Run a block (validation, say) without advancing the training run's random streams."""
    state = capture_rng()
    try:
        yield
    finally:
        restore_rng(*state)
