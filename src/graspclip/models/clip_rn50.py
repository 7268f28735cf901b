"""CLIP RN50 (the paper's encoders) through open_clip, with features taken as CLIPort takes them.

Visual: the ResNet stages before the attention pool (layer1 256 ch /4 = low, layer3 1024 ch /16
= mid, layer4 2048 ch /32 = high); skipping the pool lets any input size work. The paper's
1024-d v_high is CLIPort's trainable 2048 -> 1024 conv, which lives in the fusion module
(``TaskOrientedFusion.project_high``), not here: the encoder stays frozen and exact.
Text: ``sentence`` = end-of-text token x text projection (1024-d); ``tokens`` = the final layer
norm's output before the projection (77 x 512); ``mask`` = token id != 0 (CLIP pads with 0).

Weights: ``None`` (random, e.g. for tests), an open_clip pretrained tag such as ``"openai"``
(open_clip downloads it when online; nothing else here touches the network), or a local
``.safetensors`` / open_clip checkpoint file (loaded with ``weights_only=True``).
"""

from __future__ import annotations

import copy
import os
import warnings
from pathlib import Path

import torch
from torch import nn

from ..errors import GraspclipError
from .features import TextFeatures, VisualFeatures
from .instructions import warn_if_truncated

ARCH = "RN50"
# CLIP's released RN50 weights (openai, yfcc15m, cc12m) were trained with QuickGELU; loading them
# into the plain-GELU "RN50" would quietly change every activation.
ARCH_PRETRAINED = "RN50-quickgelu"
CHECKPOINT_SUFFIXES = (".safetensors", ".pt", ".pth", ".bin", ".ckpt")
PAD_TOKEN_ID = 0


def _import_open_clip():
    try:
        import open_clip
    except ImportError as exc:
        raise GraspclipError("the 'clip-rn50' encoder needs open_clip; pip install 'graspclip[clip]'") from exc
    return open_clip


def _is_path(weights: str) -> bool:
    return os.path.exists(weights) or os.sep in weights or weights.endswith(CHECKPOINT_SUFFIXES)


def _load_state_dict(path: Path) -> dict[str, torch.Tensor]:
    if not path.is_file():
        raise GraspclipError(f"CLIP weights file not found: {path}")
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        return load_file(str(path))
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # TorchScript archives and pickled objects are refused by weights_only
        raise GraspclipError(f"{path} is not a plain state dict (OpenAI's TorchScript RN50.pt is not); load it "
                             "once with open_clip.create_model('RN50-quickgelu', pretrained=<file>) and save "
                             "model.state_dict() with safetensors") from exc
    state = state.get("state_dict", state)
    return {k.removeprefix("module."): v for k, v in state.items()}


def load_clip_rn50(weights: str | None = None) -> nn.Module:
    """An open_clip CLIP RN50 in eval mode; random weights (with a warning) when ``weights`` is None."""
    open_clip = _import_open_clip()
    if weights is None:
        warnings.warn("clip-rn50 encoder with random weights (no CLIP weights given)", stacklevel=3)
        return open_clip.create_model(ARCH, pretrained=None).eval()
    if _is_path(weights):
        state = _load_state_dict(Path(weights))  # before building the model: a bad file fails fast
        model = open_clip.create_model(ARCH_PRETRAINED, pretrained=None)
        try:
            model.load_state_dict(state)
        except RuntimeError as exc:
            raise GraspclipError(f"{weights} does not hold CLIP RN50 weights: {exc}") from exc
        return model.eval()
    try:
        return open_clip.create_model(ARCH_PRETRAINED, pretrained=weights).eval()
    except Exception as exc:  # unknown tag, or offline
        raise GraspclipError(f"could not load CLIP RN50 weights {weights!r} through open_clip (it downloads "
                             f"pretrained tags, so it needs the network once): {exc}") from exc


# CLIP's image normalisation (OpenAI's dataset statistics, as open_clip.OPENAI_DATASET_MEAN/STD).
CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)


class ClipResNetVisual(nn.Module):
    """The ModifiedResNet trunk of a CLIP model, returning layer1 / layer3 / layer4."""

    def __init__(self, trunk: nn.Module):
        super().__init__()
        self.trunk = trunk
        del self.trunk.attnpool  # never used: features are taken before the attention pool
        self.channels = tuple(layer[-1].conv3.out_channels for layer in (trunk.layer1, trunk.layer3, trunk.layer4))
        self.register_buffer("mean", torch.tensor(CLIP_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(CLIP_STD).view(1, 3, 1, 1), persistent=False)

    def stage_copy(self, level: str) -> nn.Module:
        """A copy of the stages that end at ``level`` ("mid": layer2 and layer3, "high": layer4), for
        a model that tunes its own (``tune_mid``, ``tune_high``)."""
        t = self.trunk
        return copy.deepcopy(nn.Sequential(t.layer2, t.layer3) if level == "mid" else t.layer4)

    def forward_until(self, images: torch.Tensor, level: str) -> tuple[torch.Tensor, ...]:
        """The levels up to ``level`` ("low" or "mid"), skipping the layers after it."""
        t = self.trunk
        low = t.layer1(t.stem((images - self.mean) / self.std))
        return (low,) if level == "low" else (low, t.layer3(t.layer2(low)))

    def forward(self, images: torch.Tensor) -> VisualFeatures:
        """``images`` (B, 3, H, W) in [0, 1]."""
        low, mid = self.forward_until(images, "mid")
        return VisualFeatures(low=low, mid=mid, high=self.trunk.layer4(mid))


class ClipText(nn.Module):
    """CLIP's text transformer, returning the pooled sentence and the per-token features."""

    def __init__(self, clip: nn.Module):
        super().__init__()
        open_clip = _import_open_clip()
        self.tokenizer = open_clip.get_tokenizer(ARCH)
        self.max_tokens = self.tokenizer.context_length
        self.token_embedding = clip.token_embedding
        self.positional_embedding = clip.positional_embedding
        self.transformer = clip.transformer
        self.ln_final = clip.ln_final
        self.text_projection = clip.text_projection
        self.register_buffer("attn_mask", clip.attn_mask, persistent=False)
        self.pool_type = clip.text_pool_type
        self.token_dim = clip.transformer.width
        self.sentence_dim = clip.text_projection.shape[1]

    def forward(self, instructions: list[str]) -> TextFeatures:
        from open_clip.transformer import text_global_pool

        for text in instructions:  # SOT + BPE tokens + EOT
            warn_if_truncated(text, len(self.tokenizer.encode(text)) + 2, self.max_tokens)
        ids = self.tokenizer(instructions).to(self.positional_embedding.device)
        x = self.token_embedding(ids) + self.positional_embedding
        tokens = self.ln_final(self.transformer(x, attn_mask=self.attn_mask))
        sentence = text_global_pool(tokens, ids, self.pool_type) @ self.text_projection
        return TextFeatures(sentence=sentence, tokens=tokens, mask=ids != PAD_TOKEN_ID)
