"""TAG, the task-agnostic grasp detector: GraspCLIP with the language removed.

* The network is GraspCLIP itself with ``fusion=TAG_FUSION`` (no grounding at either stage), so it
  shares the encoders, decoder, heads, loss and training code with the main model; it is given a
  fixed placeholder instruction, never the user's.
* Its training target is every valid grasp of every object in the scene, whatever the task
  (:func:`task_agnostic` wraps a GraspDataset's reader; augmentation, resizing and target maps work
  as for any dataset).
* At test time it picks among its top ``TAG_CANDIDATES`` quality peaks at random, as the paper's TAG
  "randomly ranks each candidate's task suitability" (:class:`RandomChoice`). The draw is seeded by
  (seed, the image's pixels): the same image gets the same choice whatever the instruction.

:class:`TagMethod` is what CLIP+TAG and OG+TAG build on: a trained TAG network and how a method
turns its candidates or maps into a ranking.
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import Sequence

import numpy as np
import torch
from torch import nn

from ..evaluate import input_encodings
from ..grasp import Grasp

TAG_FUSION = ("none", "none")
# Candidates TAG chooses among: about two per object of the dataset's 1-6-object scenes (mean 3.8),
# so every visible object usually has one; the paper does not give its number.
TAG_CANDIDATES = 10
TAG_STREAM = 13  # TAG's random stream under the seed (apart from the dataset's streams 11, 12)
BLIND_INSTRUCTION = "grasp an object"  # what the language-free network is given (it reads no words)
HASH_BYTES = 8  # of the pixels' sha256, as the integer that seeds an image's draw
PIXEL_LEVELS = 255  # images are 8-bit scenes scaled to [0, 1]


# ---- the training target --------------------------------------------------------------------
def scene_grasps(annotation: dict) -> tuple[Grasp, ...]:
    """Every valid grasp of every object in a scene (annotations.jsonl line), once each, in file order."""
    rows = dict.fromkeys(tuple(row) for entry in annotation["tasks"] for row in entry["grasps"])
    return tuple(Grasp.from_array(r) for r in rows)


class TaskAgnosticReader:
    """A DatasetReader whose samples have the whole scene's grasps as ground truth (instructions,
    images and everything else unchanged)."""

    def __init__(self, reader) -> None:
        self._reader = reader

    def __getattr__(self, name: str):
        if name == "_reader":  # not set yet (copy / unpickling): no recursion
            raise AttributeError(name)
        return getattr(self._reader, name)

    def sample(self, sample: dict, rng: np.random.Generator, templates: str = "train"):
        found = self._reader.sample(sample, rng, templates)
        return dataclasses.replace(found, grasps=scene_grasps(self._reader.annotations[sample["scene"]]))


def task_agnostic(dataset):
    """``dataset`` (a GraspDataset) with every sample's target the scene's grasps; returns it."""
    if not isinstance(dataset.reader, TaskAgnosticReader):
        dataset.reader = TaskAgnosticReader(dataset.reader)
    return dataset


# ---- methods built on a trained TAG network --------------------------------------------------
def image_rng(seed: int, image) -> np.random.Generator:
    """A generator fixed by the seed and the image's pixels (a (3, H, W) tensor in [0, 1]), not the
    instruction. Pixels, not features: they are exact, features may differ in the last bit with
    the batch they were computed in."""
    pixels = (image.detach().cpu() * PIXEL_LEVELS).round().to(torch.uint8).contiguous().numpy().tobytes()
    key = int.from_bytes(hashlib.sha256(pixels).digest()[:HASH_BYTES], "little")
    return np.random.default_rng([seed, TAG_STREAM, key])


class TagMethod(nn.Module):
    """A trained TAG network plus a decision rule, which evaluate() calls through ``predict_samples``
    (from the whole batch) or ``predict_batch`` (from image encodings), as it calls GraspCLIP."""

    def __init__(self, tag: nn.Module, candidates: int = TAG_CANDIDATES):
        super().__init__()
        self.tag, self.candidates = tag, candidates

    @property
    def config(self):
        return self.tag.config

    def encode_visual(self, images):
        return self.tag.encode_visual(images)

    def encode_text(self, instructions: Sequence[str]):
        return self.tag.encode_text(instructions)

    def tag_predict(self, encodings: Sequence, top_k: int, return_maps: bool = False) -> list:
        """TAG's own ranked candidates (at least ``self.candidates``), blind to the instruction."""
        return self.tag.predict_batch(list(encodings), [BLIND_INSTRUCTION] * len(encodings),
                                      top_k=max(top_k, self.candidates), return_maps=return_maps)


class RandomChoice(TagMethod):
    """TAG's candidates in a random order, seeded by (``seed``, the image)."""

    def __init__(self, tag: nn.Module, seed: int = 0, candidates: int = TAG_CANDIDATES):
        super().__init__(tag, candidates)
        self.seed = seed

    @torch.no_grad()
    def predict_samples(self, batch: dict, top_k: int, features=None) -> list[list[Grasp]]:
        encodings = input_encodings(self.tag, batch["image"], features)
        out = []
        for image, ranked in zip(batch["image"], self.tag_predict(encodings, top_k)):
            order = image_rng(self.seed, image).permutation(len(ranked))
            out.append([ranked[i] for i in order][:top_k])
        return out
