"""A second, zoomed look at the top-K grasp centres: which object is under each, and is it the one asked for?

    look = SecondLook.from_pretrained(model_dir)             # model_dir/second_look.{json,safetensors}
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
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ..errors import GraspclipError
from ..fileio import write_text_atomic
from ..grasp import Grasp
from ..inference import PAD_VALUE, to_rgb_uint8

CONFIG_NAME = "second_look.json"
WEIGHTS_NAME = "second_look.safetensors"
MATCH_FLOOR = 1e-4  # keeps log(match) finite where the classifier rules every wanted category out


@dataclass
class SecondLookConfig:
    categories: list[str] = field(default_factory=list)  # the classifier's outputs, in order
    crop_side: int = 128  # original image pixels
    crop_input: int = 224  # the crop's side as the encoder sees it
    top_k: int = 3  # candidates reranked (chosen on data/val: docs/training.md, "A second look")
    alpha: float = 1.0  # weight of the model's own logit
    beta: float = 0.0  # weight of the crop's match with the instruction


def crop_at(rgb: np.ndarray, x: float, y: float, side: int) -> np.ndarray:
    """The (side, side, 3) square of ``rgb`` centred on (x, y), grey beyond the image's edge."""
    x0, y0 = int(round(x - side / 2)), int(round(y - side / 2))
    out = np.full((side, side, 3), PAD_VALUE, np.uint8)
    h, w = rgb.shape[:2]
    sy, sx, ey, ex = max(0, y0), max(0, x0), min(h, y0 + side), min(w, x0 + side)
    if ey > sy and ex > sx:
        out[sy - y0:ey - y0, sx - x0:ex - x0] = rgb[sy:ey, sx:ex]
    return out


def crop_batch(rgb: np.ndarray, points: np.ndarray, side: int, size: int) -> torch.Tensor:
    """(N, 3, size, size) float crops in [0, 1] centred on ``points`` (N, 2) original pixels."""
    from PIL import Image

    crops = [np.asarray(Image.fromarray(crop_at(rgb, x, y, side)).resize((size, size), Image.BILINEAR))
             for x, y in points]
    return torch.from_numpy(np.stack(crops)).permute(0, 3, 1, 2).float().div_(255.0)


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
    return torch.logit(q.clamp(1e-6, 1 - 1e-6))


class SecondLook(nn.Module):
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
    def rerank(self, model, rgb, instruction: str, grasps: Sequence[Grasp],
               scale: float = 1.0) -> list[Grasp]:
        """``grasps`` (the model's, best first, in pixels of ``rgb``) with the first ``top_k`` reordered.
        ``scale``: pixels of ``rgb`` per original image pixel (a letterboxed input's), for the crop's side."""
        head, tail = list(grasps[:self.config.top_k]), list(grasps[self.config.top_k:])
        if len(head) < 2:
            return list(grasps)
        points = np.array([[g.x, g.y] for g in head], np.float32)
        rgb = to_rgb_uint8(rgb)  # any image predict takes
        side = max(1, round(self.config.crop_side * scale))
        feats = crop_features(model, rgb, points, side, self.config.crop_input)
        sentence = model.encode_text([instruction]).sentence.float().cpu()
        quality = torch.tensor([[g.score for g in head]], dtype=torch.float32)
        s = self.scores(quality, self.match(feats[None], sentence))[0]
        return [head[i] for i in torch.argsort(s, descending=True, stable=True).tolist()] + tail

    @torch.inference_mode()
    def predict(self, model, image, instruction: str, top_k: int = 1, encoding=None, return_maps: bool = False):
        """``model.predict`` with this look: the model's top ``max(top_k, config.top_k)``, reranked, the
        first ``top_k`` kept. ``encoding``: ``model.encode_image(image)`` if the caller has it already."""
        encoding = model.encode_image(image) if encoding is None else encoding
        out = model.predict(encoding, instruction, top_k=max(top_k, self.config.top_k), return_maps=return_maps)
        grasps, maps = out if return_maps else (out, None)
        grasps = self.rerank(model, image, instruction, grasps)[:top_k]
        return (grasps, maps) if return_maps else grasps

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
    def from_pretrained(cls, directory) -> "SecondLook":
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        from .serialization import weights_error

        directory = Path(directory)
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
