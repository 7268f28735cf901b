"""Process-wide numeric settings for fast CPU inference and training, and the rewrite of a frozen
network into its faster inference form (``fold_batchnorm``)."""

from __future__ import annotations

import contextlib

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

_SUBNORMAL = 1e-39  # below float32's smallest normal (1.18e-38)


def flush_denormals() -> bool:
    """Treat subnormal floats as zero on CPU (x86 FTZ/DAZ). Returns whether the CPU supports it.

    Why: models trained with torch's Adam have FAG weights decayed towards 0 (its decay pulls a weight
    the loss cannot reach to 0: docs/training.md, Study 22), which give subnormal activations, and x86
    kernels run several times slower on them. Measured with the shipped cpu-preset model, one thread,
    batch 8: forward + backward 3.6 s -> 0.7 s (a fresh model: 0.6 s either way). Values below ~1e-38
    become 0; no result changes at float32 precision.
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


def fold_batchnorm(module: nn.Module) -> int:
    """Fold every eval-mode BatchNorm2d into the Conv2d just before it (in place); returns how many.

    A frozen BatchNorm is a per-channel affine map, so conv -> BN equals one conv with scaled
    weights and a bias: one pass over the activations instead of two (same outputs within float
    rounding). "Just before" means the previous child of the same parent, which is the data flow
    in timm's EfficientNet blocks (conv_pw, bn1, conv_dw, bn2, ...). timm's BatchNormAct2d (BN,
    dropout, activation in one module) keeps its dropout and activation.
    """
    folded = 0
    for parent in list(module.modules()):
        children = list(parent.named_children())
        for (conv_name, conv), (bn_name, bn) in zip(children, children[1:]):
            if not (isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d)) or bn.training:
                continue
            setattr(parent, conv_name, fuse_conv_bn_eval(conv, bn))
            rest = [m for m in (getattr(bn, "drop", None), getattr(bn, "act", None)) if m is not None]
            setattr(parent, bn_name, nn.Sequential(*rest) if rest else nn.Identity())
            folded += 1
    return folded


def folded_channels_last(module: nn.Module) -> nn.Module:
    """An eval-mode copy of ``module`` with its BatchNorms folded (:func:`fold_batchnorm`) in
    channels-last layout: the inference form of frozen or tuned backbone stages. At one thread their
    depthwise convs are memory-bound, and channels-last spares oneDNN a reorder of every activation."""
    import copy

    with torch.no_grad():
        fast = copy.deepcopy(module).eval()
        fold_batchnorm(fast)
    return fast.to(memory_format=torch.channels_last)
