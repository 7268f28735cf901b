"""Process-wide numeric settings for fast CPU inference and training."""

from __future__ import annotations

import contextlib

import torch

_SUBNORMAL = 1e-39  # below float32's smallest normal (1.18e-38)


def flush_denormals() -> bool:
    """Treat subnormal floats as zero on CPU (x86 FTZ/DAZ). Returns whether the CPU supports it.

    Why: trained weights (Adam's weight decay drives unused ones towards 0, the FAG gates start at
    0) give subnormal activations, and x86 kernels run several times slower on them. Measured with
    the shipped cpu-preset model, one thread, batch 8: forward + backward 3.6 s -> 0.7 s (a fresh
    model: 0.6 s either way). Values below ~1e-38 become 0; no result changes at float32 precision.
    """
    return torch.set_flush_denormal(True)


def denormals_flushed() -> bool:
    """Whether subnormals are flushed right now (torch has no getter for the flag)."""
    return (torch.tensor([_SUBNORMAL]) * 1.0).item() == 0.0


@contextlib.contextmanager
def flushed_denormals():
    """:func:`flush_denormals` for a block, then the previous state: a library call such as
    training should not leave the flag on for the caller (Hypothesis, for one, refuses to run)."""
    before = denormals_flushed()
    flush_denormals()
    try:
        yield
    finally:
        torch.set_flush_denormal(before)
