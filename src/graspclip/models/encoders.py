"""Frozen encoders behind one interface, and a registry of the configurations graspclip ships.

An encoder is a visual backbone (images in [0, 1] -> ``VisualFeatures``) composed with a text
backbone (instructions -> ``TextFeatures``). Both are frozen: no parameter requires a gradient,
they run under ``no_grad``, and they stay in eval mode even when the parent model is put in
``train()`` (BatchNorm statistics and dropout of a frozen network must not change).

    create_encoder("offline")                       # ImageNet EfficientNet-Lite0 + MiniLM-L6 (default)
    create_encoder("clip-rn50", weights="openai")   # the paper's CLIP RN50 (tag, file, or None = random)
    create_encoder("random", seed=0)                # offline architectures, untrained (ablation)
"""

from __future__ import annotations

import contextlib
from typing import Callable, Sequence

import torch
from torch import nn

from ..errors import GraspclipError
from .features import TextFeatures, VisualFeatures
from .instructions import validate_instructions

DEFAULT_ENCODER = "offline"
DEFAULT_SEED = 0
FAST_TEXT_AFTER = 2  # FrozenEncoder.encode_text(fast=True) builds the text inference form at this call


class FrozenEncoder(nn.Module):
    """A frozen visual backbone and text backbone, exposing their output sizes for fusion."""

    def __init__(self, visual: nn.Module, text: nn.Module):
        super().__init__()
        self.visual = visual
        self.text = text
        self.requires_grad_(False)
        self.train(False)

    @property
    def channels(self) -> tuple[int, int, int]:
        """Channels of (low, mid, high)."""
        return tuple(self.visual.channels)

    @property
    def sentence_dim(self) -> int:
        return self.text.sentence_dim

    @property
    def token_dim(self) -> int:
        return self.text.token_dim

    @property
    def max_tokens(self) -> int:
        return self.text.max_tokens

    def train(self, mode: bool = True) -> "FrozenEncoder":
        return super().train(False)  # frozen means frozen, whatever the parent asks

    @torch.no_grad()
    def encode_visual(self, images: torch.Tensor, fast: bool = False) -> VisualFeatures:
        """``fast``: through the backbone's inference form (its ``for_inference()``, if it has one:
        e.g. BatchNorm folded), built on first use; the same features within float rounding.
        Prediction asks for it; training and the feature cache do not, so cached features and
        their keys stay those of the plain backbone."""
        if images.ndim != 4 or images.shape[1] != 3:
            raise GraspclipError(f"images must be (B, 3, H, W), got {tuple(images.shape)}")
        return (self._inference_visual() if fast else self.visual)(images)

    @torch.no_grad()
    def encode_until(self, images: torch.Tensor, level: str, fast: bool = False) -> tuple[torch.Tensor, ...] | None:
        """The levels up to ``level`` ("low" or "mid") without the stages after it, where the backbone
        can stop there (its ``forward_until``); None where it cannot. For a model that tunes its own
        stages (``tune_mid``, ``tune_high``)."""
        visual = self._inference_visual() if fast else self.visual
        stop = getattr(visual, "forward_until", None)
        return None if stop is None else stop(images, level)

    def _inference_visual(self) -> nn.Module:
        # Kept outside the module tree (not a submodule): state_dict, parameters() and the cache's
        # fingerprint see only the plain backbone. Rebuilt when the backbone moved (.to(...)).
        param = next(self.visual.parameters(), None)
        where = None if param is None else (param.device, param.dtype)
        built = self.__dict__.get("_inference_form")
        if built is None or built[0] != where:
            make = getattr(self.visual, "for_inference", None)
            built = self.__dict__["_inference_form"] = (where, make() if make is not None else self.visual)
        return built[1]

    @torch.no_grad()
    def encode_text(self, instructions: Sequence[str], fast: bool = False) -> TextFeatures:
        """``fast``: through the text backbone's inference form (its ``for_inference()``, if it has
        one: MiniLM's TorchScript trace), the same features within float rounding. Built at the
        ``FAST_TEXT_AFTER``-th fast call, so a one-shot prediction does not pay for a trace it uses once."""
        instructions = validate_instructions(instructions)
        return (self._inference_text() if fast else self.text)(instructions)

    def _inference_text(self) -> nn.Module:
        calls = self.__dict__["_fast_text_calls"] = self.__dict__.get("_fast_text_calls", 0) + 1
        param = next(self.text.parameters(), None)
        where = None if param is None else (param.device, param.dtype)
        built = self.__dict__.get("_inference_text_form")
        if built is None or built[0] != where:
            make = getattr(self.text, "for_inference", None)
            if make is None or calls < FAST_TEXT_AFTER:
                return self.text
            built = self.__dict__["_inference_text_form"] = (where, make())
        return built[1]

    def tuned_stage(self, level: str) -> "TunedStage":
        """A trainable copy of the visual backbone's stages that end at ``level`` ("mid": low -> mid,
        for ``tune_mid``; "high": mid -> high, for ``tune_high``), with their pre-trained weights, so
        that it starts computing what the frozen backbone computes."""
        make = getattr(self.visual, "stage_copy", None)
        if make is None:
            raise GraspclipError(f"tune_{level}: the visual backbone {type(self.visual).__name__} cannot hand out "
                                 f"its stages that end at the {level} level")
        return TunedStage(make(level))


class TunedStage(nn.Module):
    """Backbone stages that train (their weights), with BatchNorm statistics kept frozen.

    Why frozen statistics: batches here are a few samples, often of one scene, so batch statistics
    would be noisy and would drift from the ImageNet ones the rest of the backbone was trained with.
    """

    def __init__(self, stage: nn.Module):
        super().__init__()
        self.stage = stage.requires_grad_(True)
        self.train(False)

    def train(self, mode: bool = True) -> "TunedStage":
        super().train(mode)
        for m in self.modules():
            if isinstance(m, nn.modules.batchnorm._BatchNorm):
                m.eval()
        return self

    def forward(self, x: torch.Tensor, fast: bool = False) -> torch.Tensor:
        """``fast`` (prediction, eval mode): through an inference form of the stages, BatchNorm folded
        into the convs and channels-last, as the frozen encoder's ``for_inference``; the same output
        within float rounding. Rebuilt whenever the weights changed (an optimiser step, a load)."""
        if not fast or self.training:
            return self.stage(x)
        return self._inference_stage()(x.contiguous(memory_format=torch.channels_last)).contiguous()

    def _inference_stage(self) -> nn.Module:
        from .runtime import folded_channels_last

        # Kept outside the module tree (not a submodule), so state_dict and parameters() see only the
        # trainable stages. Tensor versions grow with every in-place update, so a stale copy shows.
        params = list(self.stage.parameters())
        key = (params[0].device, params[0].dtype, tuple(p._version for p in params)) if params else None
        built = self.__dict__.get("_inference_form")
        if built is None or built[0] != key:
            built = self.__dict__["_inference_form"] = (key, folded_channels_last(self.stage))
        return built[1]


# ---- registry -------------------------------------------------------------------------------
_ENCODERS: dict[str, Callable[..., FrozenEncoder]] = {}


def register_encoder(name: str):
    """Decorator: make ``fn(**options) -> FrozenEncoder`` available as ``create_encoder(name)``."""
    def decorate(fn: Callable[..., FrozenEncoder]):
        if name in _ENCODERS:
            raise ValueError(f"encoder {name!r} is already registered")
        _ENCODERS[name] = fn
        return fn
    return decorate


def list_encoders() -> list[str]:
    return sorted(_ENCODERS)


def create_encoder(name: str = DEFAULT_ENCODER, **options) -> FrozenEncoder:
    if name not in _ENCODERS:
        raise GraspclipError(f"unknown encoder {name!r}; choose one of {', '.join(list_encoders())}")
    try:
        return _ENCODERS[name](**options)
    except TypeError as exc:  # a misspelt option: say which encoder rejected it
        raise GraspclipError(f"encoder {name!r} does not accept options {sorted(options)}: {exc}") from exc


@contextlib.contextmanager
def seeded(seed: int):
    """Deterministic initialisation without disturbing the caller's global RNG stream."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield


# ---- the shipped configurations -------------------------------------------------------------
def _offline_architecture(pretrained: bool) -> FrozenEncoder:
    from .efficientnet import EfficientNetLite0
    from .minilm import MiniLM

    return FrozenEncoder(EfficientNetLite0(pretrained=pretrained), MiniLM(pretrained=pretrained))


@register_encoder("offline")
def offline_encoder() -> FrozenEncoder:
    """ImageNet EfficientNet-Lite0 and all-MiniLM-L6-v2, both from PyPI packages (no download)."""
    return _offline_architecture(pretrained=True)


@register_encoder("random")
def random_encoder(seed: int = DEFAULT_SEED) -> FrozenEncoder:
    """The offline architectures with seeded random weights: the no-pre-training ablation."""
    with seeded(seed):
        return _offline_architecture(pretrained=False)


@register_encoder("clip-rn50")
def clip_rn50_encoder(weights: str | None = None, seed: int = DEFAULT_SEED) -> FrozenEncoder:
    """The paper's CLIP RN50 visual and text towers. ``seed`` only matters for random weights."""
    from .clip_rn50 import ClipResNetVisual, ClipText, load_clip_rn50

    with seeded(seed):
        clip = load_clip_rn50(weights)
    return FrozenEncoder(ClipResNetVisual(clip.visual), ClipText(clip))
