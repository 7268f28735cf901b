"""OG+TAG (object grounding, then a task-agnostic detector): every object proposal is scored
against the instruction by the image-text similarity, and TAG's best grasps inside the winning box
are the answer. Proposals are the renderer's instance boxes (see :mod:`.crops`), so this is an
upper bound on OG+TAG with a real detector."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

from ..errors import GraspclipError
from ..evaluate import input_encodings
from ..grasp import Grasp
from .crops import Box, CropScorer, instance_boxes
from .tag import TAG_CANDIDATES, TagMethod


def best_box(boxes: Sequence[Box], scores: Sequence[float]) -> Box | None:
    """The highest-scoring box (the first of equals); None when there is none."""
    return boxes[int(np.argmax(scores))] if len(boxes) else None


def box_mask(box: Box, map_size: int, input_size: int) -> np.ndarray:
    """(map_size, map_size) bool: map pixels whose centre lies inside ``box`` (input pixels)."""
    centres = (np.arange(map_size) + 0.5) * (input_size / map_size)
    x0, y0, x1, y1 = box
    return ((centres >= y0) & (centres < y1))[:, None] & ((centres >= x0) & (centres < x1))[None, :]


class OGTAG(TagMethod):
    needs_masks = True  # evaluation must open the dataset with_masks=True

    def __init__(self, tag, scorer: CropScorer, candidates: int = TAG_CANDIDATES):
        super().__init__(tag, candidates)
        self.scorer = scorer

    def winning_boxes(self, batch: dict) -> list[Box | None]:
        """Per sample, the instance box whose crop best matches its instruction."""
        if "instance" not in batch:
            raise GraspclipError("OG+TAG needs the instance masks: open the dataset with with_masks=True")
        texts = self.encode_text(batch["instruction"]).rows()
        out = []
        for image, instance, text in zip(batch["image"], batch["instance"], texts):
            boxes = [b for _, b in instance_boxes(instance.numpy())]
            out.append(best_box(boxes, self.scorer.scores(image, boxes, text)))
        return out

    def in_box(self, ranked: list[Grasp], maps: dict, encoding, box: Box | None, top_k: int) -> list[Grasp]:
        """TAG's best grasps with their centre in ``box``; TAG's own ranking when no object is visible."""
        if box is None:
            return ranked[:top_k]
        c = self.config
        quality = np.where(box_mask(box, c.map_size, c.input_size), maps["quality"], 0.0)
        size = (c.input_size, c.input_size)
        found = self.tag.codec.decode(quality, maps["angle"], maps["width"], size, top_k, angle_logits=False)
        return [encoding.transform.to_original(g) for g in found]

    @torch.no_grad()
    def predict_samples(self, batch: dict, top_k: int, features=None) -> list[list[Grasp]]:
        encodings = input_encodings(self.tag, batch["image"], features)
        boxes = self.winning_boxes(batch)
        return [self.in_box(ranked, maps, enc, box, top_k)
                for (ranked, maps), enc, box in zip(self.tag_predict(encodings, top_k, return_maps=True),
                                                     encodings, boxes)]
