"""Tiny stand-ins shared by the training and evaluation tests (no test functions here).

* ``tiny_model()``: the real GraspCLIP fusion and decoder on a 64-px input, with a tiny frozen
  encoder instead of EfficientNet + MiniLM, so a training step takes milliseconds.
* ``FakeGraspDataset``: items shaped exactly like ``graspclip.data.GraspDataset``'s, with a new
  instruction each epoch as the real training side has.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from graspclip.grasp import Grasp
from graspclip.models import GraspCLIP, ModelConfig
from graspclip.models.encoders import FrozenEncoder
from graspclip.models.features import TextFeatures, VisualFeatures

from .models import one_thread

INPUT = 64
TOKENS = 12
WORDS = ("pick up the mug", "use the knife to cut", "hand me something to stir with", "grab the hammer")


class TinyVisual(nn.Module):
    channels = (8, 16, 32)  # low /4, mid /16, high /32

    def __init__(self):
        super().__init__()
        self.low = nn.Conv2d(3, 8, 4, stride=4)
        self.mid = nn.Conv2d(8, 16, 4, stride=4)
        self.high = nn.Conv2d(16, 32, 2, stride=2)

    def forward(self, images):
        low = torch.relu(self.low(images))
        mid = torch.relu(self.mid(low))
        return VisualFeatures(low, mid, torch.relu(self.high(mid)))


class TinyText(nn.Module):
    sentence_dim = token_dim = 16
    max_tokens = TOKENS

    def __init__(self):
        super().__init__()
        self.embed = nn.Embedding(256, 16)

    def forward(self, instructions):
        ids = [list(t.encode()[:TOKENS]) for t in instructions]
        n = max(len(i) for i in ids)
        mask = torch.tensor([[j < len(i) for j in range(n)] for i in ids])
        tokens = self.embed(torch.tensor([i + [0] * (n - len(i)) for i in ids])) * mask[..., None]
        return TextFeatures(tokens.sum(1) / mask.sum(1, keepdim=True), tokens, mask)


def tiny_config(**overrides) -> ModelConfig:
    values = dict(input_size=INPUT, map_size=INPUT // 2, high_dim=16, stage_dims=(16, 8), num_heads=2,
                  ffn_ratio=1, decoder_dims=(8,), decoder_upsample=(1,))
    return ModelConfig.from_preset("cpu", **{**values, **overrides})


class DropoutGraspCLIP(GraspCLIP):
    """GraspCLIP plus dropout on its input features: a step that draws from the global torch RNG,
    so an exact-resume test fails if the RNG state is not restored."""

    def forward_features(self, visual, text, **options):
        visual = VisualFeatures(visual.low, visual.mid, F.dropout(visual.high, 0.2, self.training))
        return super().forward_features(visual, text, **options)


def tiny_model(seed: int = 0, cls=DropoutGraspCLIP, **overrides) -> GraspCLIP:
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        return cls(tiny_config(**overrides), encoder=FrozenEncoder(TinyVisual(), TinyText()))


class FakeGraspDataset(torch.utils.data.Dataset):
    """``n`` synthetic scenes: a bright bar on grey, its grasp across the bar's middle."""

    def __init__(self, n: int = 6, side: str = "train", split: str = "scene", with_maps: bool = True,
                 model: GraspCLIP | None = None):
        self.n, self.side, self.split, self.templates = n, side, split, "train"
        self.with_maps = with_maps
        self.codec = (model or tiny_model()).codec
        self.epoch = 0
        self.reads: list[int] = []  # indices read, so tests can see what was loaded

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return self.n

    def grasp(self, i: int) -> Grasp:
        angle = math.pi * (i % 4) / 4 - math.pi / 2
        return Grasp(16 + 5 * i % 32, 20 + 7 * i % 24, angle, 14.0, 6.0)

    def __getitem__(self, i: int) -> dict:
        self.reads.append(i)
        g = self.grasp(i)
        image = torch.full((3, INPUT, INPUT), 0.5)
        mask = torch.from_numpy(g.mask((INPUT, INPUT)))
        image[:, mask] = torch.tensor([0.9, 0.2, 0.1 * (i % 3)])[:, None]
        epoch = self.epoch if self.side == "train" else 0
        item = {"image": image, "instruction": WORDS[(i + epoch) % len(WORDS)],
                "grasps": torch.tensor(g.to_array(), dtype=torch.float32)[None],
                "meta": {"sample_id": i, "kind": "object" if i % 2 else "task_only", "task": ("cut", "pour")[i % 2],
                         "target_category": ("knife", "mug", "spoon")[i % 3]}}
        if self.with_maps:
            maps = self.codec.encode([g], (INPUT, INPUT), (INPUT // 2, INPUT // 2))
            item["maps"] = {"quality": torch.from_numpy(maps["quality"])[None],
                            "angle": torch.from_numpy(maps["angle"]),
                            "width": torch.from_numpy(maps["width"])[None]}
        return item


single_thread = one_thread  # the name the training tests use


def run_dir_tensors(path) -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    return load_file(str(path))
