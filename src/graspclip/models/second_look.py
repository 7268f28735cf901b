"""A second, zoomed look at the top-K grasp centres: which object is under each, and is it the one asked for?

    look = SecondLook.from_pretrained(model_dir)             # model_dir/second_look.{json,safetensors}; None: shipped
    grasps = look.rerank(model, rgb, instruction, grasps)    # the model's top-K, reordered
    grasps = look.predict(model, rgb, instruction, top_k=1)  # model.predict with the look

The whole-image network confuses look-alike tools (toothbrush and paintbrush, spatula and trowel); seen
alone, zoomed, an object is named right more often. Each candidate centre gets a square crop of
``crop_side`` original pixels fed to the model's own frozen visual encoder at ``crop_input`` px; its
features (the /16 and /32 maps read at the crop's centre, and the /32 map's mean) go through a linear
category classifier, P_crop(c | crop). A linear map of the sentence vector says which categories the
instruction asks for, P_want(c | s). Candidate k then scores
``alpha * logit(q_k) + beta * log(sum_c P_crop(c | k) * P_want(c | s) + MATCH_FLOOR)``, and the K
candidates are sorted by it. ``graspclip.train.second_look`` fits it (docs/training.md, "A second look").
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ..errors import GraspclipError
from ..fileio import write_text_atomic
from ..grasp import Grasp
from ..inference import crops_at
from ..reranking import Reranker, SecondLookConfig

CONFIG_NAME = "second_look.json"
WEIGHTS_NAME = "second_look.safetensors"
MATCH_FLOOR = 1e-4  # keeps log(match) finite where the classifier rules every wanted category out


def crop_batch(rgb: np.ndarray, points: np.ndarray, side: int, size: int) -> torch.Tensor:
    """(N, 3, size, size) float crops in [0, 1] centred on ``points`` (N, 2) original pixels."""
    return torch.from_numpy(crops_at(rgb, points, side, size)).permute(0, 3, 1, 2).float().div_(255.0)


def centre_features(mid: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """(N, Cm, h, w), (N, Ch, h', w') crop maps -> (N, Cm + 2 Ch): both read at the centre, and high's mean."""
    centre = torch.zeros(mid.shape[0], 1, 1, 2, dtype=mid.dtype)
    read = lambda f: F.grid_sample(f, centre, align_corners=False)[:, :, 0, 0]  # noqa: E731
    return torch.cat([read(mid), read(high), high.mean((2, 3))], 1)


def feature_dim(channels: Sequence[int]) -> int:
    """The width of :func:`centre_features` for an encoder's (low, mid, high) channels."""
    return channels[1] + 2 * channels[2]


def crop_features(model, rgb: np.ndarray, points: np.ndarray, side: int, size: int,
                  batch: int = 16) -> torch.Tensor:
    """The frozen encoder's :func:`centre_features` of crops around ``points`` (N, 2) of ``rgb``."""
    out = []
    with torch.inference_mode():
        for j in range(0, len(points), batch):
            v = model.encode_visual(crop_batch(rgb, points[j:j + batch], side, size), fast=True)
            out.append(centre_features(v.mid.float().cpu(), v.high.float().cpu()))
    if not out:
        return torch.zeros(0, feature_dim(model.encoder.channels))
    return torch.cat(out)


def logit(q: torch.Tensor) -> torch.Tensor:
    q = q.clamp(1e-6, 1 - 1e-6)
    return torch.log(q) - torch.log1p(-q)  # torch.logit, in ops ONNX has


class SecondLook(nn.Module, Reranker):
    """The crop classifier and the instruction's wanted categories (weights), with their config."""

    def __init__(self, config: SecondLookConfig, feature_dim: int, sentence_dim: int):
        super().__init__()
        self.config = config
        classes = len(config.categories)
        self.register_buffer("feature_mean", torch.zeros(feature_dim))
        self.register_buffer("feature_std", torch.ones(feature_dim))
        self.classify = nn.Linear(feature_dim, classes)
        self.want = nn.Linear(sentence_dim, classes)

    def category_log_probs(self, features: torch.Tensor) -> torch.Tensor:
        return torch.log_softmax(self.classify((features - self.feature_mean) / self.feature_std), -1)

    def match(self, features: torch.Tensor, sentence: torch.Tensor) -> torch.Tensor:
        """(N, K, F) crop features, (N, Ds) sentences -> (N, K) log-chance the crop shows a wanted category."""
        p_crop = self.category_log_probs(features).exp()
        p_want = torch.sigmoid(self.want(sentence))
        return torch.log(torch.einsum("nkc,nc->nk", p_crop, p_want) + MATCH_FLOOR)

    def scores(self, quality: torch.Tensor, match: torch.Tensor) -> torch.Tensor:
        return self.config.alpha * logit(quality) + self.config.beta * match

    @torch.inference_mode()
    def candidate_scores(self, model, rgb: np.ndarray, instruction: str, head: Sequence[Grasp],
                         side: int) -> np.ndarray:
        points = np.array([[g.x, g.y] for g in head], np.float32)
        feats = crop_features(model, rgb, points, side, self.config.crop_input)
        sentence = model.encode_text([instruction], fast=True).sentence.float().cpu()  # as predict encoded it
        quality = torch.tensor([[g.score for g in head]], dtype=torch.float32)
        return self.scores(quality, self.match(feats[None], sentence))[0].numpy()

    # ---- saving and loading ---------------------------------------------------------------
    def save_pretrained(self, directory) -> Path:
        from .. import __version__
        from .serialization import save_safetensors_atomic

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        save_safetensors_atomic(dict(self.state_dict()), directory / WEIGHTS_NAME,
                                {"format": "pt", "graspclip_version": __version__})
        write_text_atomic(directory / CONFIG_NAME, json.dumps(asdict(self.config), indent=2) + "\n")
        return directory

    @staticmethod
    def exists(directory) -> bool:
        return (Path(directory) / CONFIG_NAME).is_file()

    @classmethod
    def from_pretrained(cls, directory=None) -> "SecondLook":
        """The second look saved in ``directory`` (beside a model's files); None: the shipped model's."""
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        from .graspclip import shipped_model_dir
        from .serialization import weights_error

        directory = Path(directory) if directory is not None else shipped_model_dir()
        path = directory / CONFIG_NAME
        try:
            config = SecondLookConfig(**json.loads(path.read_text(encoding="utf-8")))
        except FileNotFoundError:
            raise GraspclipError(f"{directory} has no second look ({CONFIG_NAME} is missing); fit one with "
                                 "`graspclip second-look`") from None
        except (json.JSONDecodeError, TypeError) as exc:
            raise GraspclipError(f"{path}: not a second-look config ({exc})") from None
        try:
            state = load_file(str(directory / WEIGHTS_NAME))
        except (SafetensorError, OSError) as exc:
            raise GraspclipError(weights_error(directory / WEIGHTS_NAME, exc)) from None
        try:
            look = cls(config, state["classify.weight"].shape[1], state["want.weight"].shape[1])
            look.load_state_dict(state)
        except (KeyError, RuntimeError) as exc:
            raise GraspclipError(f"{directory / WEIGHTS_NAME} does not fit {CONFIG_NAME}: {exc}") from None
        return look.eval()
