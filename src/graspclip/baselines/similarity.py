"""Image-text similarity for CLIP+TAG and OG+TAG, and Grad-CAM over it.

A similarity scores a visual feature map (the frozen encoder's ``high`` map, /32) against an
instruction's frozen text features: the cosine of an image embedding and a text embedding.

* :class:`ClipSimilarity`: CLIP's own, with the clip-rn50 encoder: CLIP's attention pool on layer4
  and CLIP's projected sentence (the encoder's ``sentence`` is already in the joint space).
* :class:`ContrastiveHead`: for encoders without a joint space (the offline EfficientNet-Lite0 +
  MiniLM, or random ones), a small head trained contrastively on object crops and their category
  names (:mod:`.head_training`). It stands in for CLIP; reports say so.

:func:`grad_cam` grounds an instruction at pixel level (Selvaraju et al.): the gradient of the score
with respect to the ``high`` map, averaged over the map, weights its channels; ReLU of the weighted
sum, upsampled to the image, is the map.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from ..errors import GraspclipError
from ..fileio import write_text_atomic
from ..models.features import TextFeatures
from ..models.serialization import save_safetensors_atomic

HEAD_DIM = 128  # joint embedding size of the contrastive head
HEAD_HIDDEN = 256
INIT_TEMPERATURE = 0.07  # CLIP's initial softmax temperature
CROP_SIZE = 96  # crops for the contrastive head: 3 x 3 cells of the /32 map, enough for one object
CLIP_CROP_SIZE = 224  # CLIP RN50's training resolution: its attention pool has a 7 x 7 grid
HEAD_WEIGHTS = "head.safetensors"
HEAD_CONFIG = "head.json"


class ImageTextSimilarity(nn.Module):
    """``forward(high, text)`` -> (B,) cosine similarity; ``crop_size`` is the crop side it expects."""

    crop_size: int = CROP_SIZE

    def image_embedding(self, high: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def text_embedding(self, text: TextFeatures) -> torch.Tensor:
        raise NotImplementedError

    def forward(self, high: torch.Tensor, text: TextFeatures) -> torch.Tensor:
        return (self.image_embedding(high) * self.text_embedding(text)).sum(-1)


class ClipSimilarity(ImageTextSimilarity):
    crop_size = CLIP_CROP_SIZE

    def __init__(self, attnpool: nn.Module):
        super().__init__()
        self.attnpool = attnpool.requires_grad_(False).eval()
        self.grid = math.isqrt(attnpool.positional_embedding.shape[0] - 1)

    @classmethod
    def load(cls, weights: str | None = None, seed: int = 0) -> "ClipSimilarity":
        """From the same CLIP weights (and seed, for random ones) as the clip-rn50 encoder's options."""
        from ..models.clip_rn50 import load_clip_rn50
        from ..models.encoders import seeded

        with seeded(seed):
            return cls(load_clip_rn50(weights).visual.attnpool)

    def image_embedding(self, high: torch.Tensor) -> torch.Tensor:
        if tuple(high.shape[-2:]) != (self.grid, self.grid):  # other input sizes: CLIP's pool has a fixed grid
            high = F.adaptive_avg_pool2d(high, self.grid)
        return F.normalize(self.attnpool(high), dim=-1)

    def text_embedding(self, text: TextFeatures) -> torch.Tensor:
        return F.normalize(text.sentence, dim=-1)


class ContrastiveHead(ImageTextSimilarity):
    """Pooled ``high`` -> MLP -> embedding; sentence -> LayerNorm -> linear -> embedding; a learnt temperature."""

    def __init__(self, visual_channels: int, sentence_dim: int, crop_size: int = CROP_SIZE, dim: int = HEAD_DIM,
                 hidden: int = HEAD_HIDDEN):
        super().__init__()
        self.options = {"visual_channels": visual_channels, "sentence_dim": sentence_dim, "crop_size": crop_size,
                        "dim": dim, "hidden": hidden}
        self.crop_size = crop_size
        self.image = nn.Sequential(nn.Linear(visual_channels, hidden), nn.ReLU(), nn.Linear(hidden, dim))
        self.text = nn.Sequential(nn.LayerNorm(sentence_dim), nn.Linear(sentence_dim, dim))
        self.logit_scale = nn.Parameter(torch.tensor(math.log(1.0 / INIT_TEMPERATURE)))

    def pooled_embedding(self, pooled: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.image(pooled), dim=-1)

    def image_embedding(self, high: torch.Tensor) -> torch.Tensor:
        return self.pooled_embedding(high.mean(dim=(2, 3)))

    def text_embedding(self, text: TextFeatures) -> torch.Tensor:
        return F.normalize(self.text(text.sentence), dim=-1)

    def save(self, directory) -> Path:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        save_safetensors_atomic(self.state_dict(), directory / HEAD_WEIGHTS, {"format": "pt"})
        write_text_atomic(directory / HEAD_CONFIG, json.dumps(self.options, indent=2, sort_keys=True) + "\n")
        return directory

    @classmethod
    def load(cls, directory) -> "ContrastiveHead":
        from safetensors.torch import load_file

        directory = Path(directory)
        for name in (HEAD_CONFIG, HEAD_WEIGHTS):
            if not (directory / name).is_file():
                raise GraspclipError(f"{directory} is not a saved contrastive head: {name} is missing")
        try:
            head = cls(**json.loads((directory / HEAD_CONFIG).read_text(encoding="utf-8")))
            head.load_state_dict(load_file(str(directory / HEAD_WEIGHTS)))
        except (TypeError, ValueError, RuntimeError) as exc:
            raise GraspclipError(f"{directory} holds an unreadable contrastive head: {exc}") from exc
        return head.eval()


def grad_cam(similarity: ImageTextSimilarity, high: torch.Tensor, text: TextFeatures,
             size: tuple[int, int]) -> torch.Tensor:
    """(B, H, W) non-negative Grad-CAM maps of each instruction's similarity to its image's ``high`` map."""
    with torch.inference_mode(False), torch.enable_grad():
        maps = high.detach().clone().requires_grad_(True)  # clone: an inference tensor cannot enter autograd
        text = TextFeatures(text.sentence.detach().clone(), text.tokens.detach().clone(), text.mask.clone())
        score = similarity(maps, text)
        # Scores are per sample, so the gradient of their sum gives each sample its own gradient.
        (grads,) = torch.autograd.grad(score.sum(), maps)
        weights = grads.mean(dim=(2, 3), keepdim=True)
        cam = F.relu((weights * maps).sum(dim=1, keepdim=True)).detach()
    return F.interpolate(cam, size=size, mode="bilinear", align_corners=False)[:, 0].clamp_(min=0.0)
