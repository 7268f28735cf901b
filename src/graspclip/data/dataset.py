"""The torch ``Dataset`` over one split side, and its collate function.

Each item is a dict::

    image        float32 (3, H, W) in [0, 1]
    instruction  str
    grasps       float32 (N, 5): x, y, theta, width, height in the returned image's pixels
    maps         {"quality": (1, h, w), "angle": (num_bins, h, w), "width": (1, h, w)}  (with map_size;
                 ``sparse_angle``: "angle_index" (M,) instead of "angle", see GraspMapCodec.encode;
                 ``target_mask``: also "target" (1, h, w), the share of each map pixel on a part
                 the instruction means, see graspclip.data.regions; ``object_mask``: also
                 "object" (1, h, w), the share on a target object, any part; ``category_mask``:
                 also "category" (h, w) int64, each map pixel's object category in the
                 ontology's order, -1 off the objects, see graspclip.data.regions.category_map)
    meta         dict: sample_id, scene, scene_id, kind, task, template_id, target_instance,
                 target_category, targets, augment (what was applied)
    instance     int64 (H, W), object index or -1          (with_masks)
    part         int64 (H, W), ontology part index or -1   (with_masks)
    depth        float32 (1, H, W), metres, 0 = no reading (with_depth)
    letterbox    the LetterboxTransform from the (augmented) image to the returned one  (fit="letterbox")

Order of operations: read -> augment (native resolution) -> resize to ``image_size`` -> maps.

``fit`` says how an image reaches ``image_size``: ``"stretch"`` resizes each axis on its own (the
grasps with it, anisotropically if need be); ``"letterbox"`` keeps the aspect ratio and pads to
the square with the very function the model predicts with
(:func:`graspclip.inference.letterbox`), so a non-square image (Cornell's 640 x 480) is
trained and evaluated in the frame it is predicted in. For a square image both give the same
pixels and grasps; training and evaluation use ``"letterbox"``.
"""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from ..errors import GraspclipError
from ..grasp import Grasp
from ..inference import letterbox  # the model's own, so training frames match predict's
from ..maps import GraspMapCodec
from ..ontology import TEMPLATE_SETS
from .augment import DEPTH_FILL, LABEL_FILL, Augment
from .reader import AUGMENT_STREAM, DatasetReader, check_choice, instruction_rng

FITS = ("stretch", "letterbox")
MASK_FILES = ("instance.png", "part.png")
DEPTH_FILE = "depth.png"


def has_masks(root: str | os.PathLike, split: str, side: str) -> bool:
    """Whether every scene of the split's side has instance and part masks (imported data may not)."""
    reader = DatasetReader(root)
    return all(reader.has_file(s["scene"], f) for s in reader.select(split, side) for f in MASK_FILES)


def _size_pair(size: int | Sequence[int] | None) -> tuple[int, int] | None:
    if size is None:
        return None
    if isinstance(size, int):
        return (size, size)
    h, w = (int(v) for v in size)
    return (h, w)


def _resize(array: np.ndarray, size: tuple[int, int], nearest: bool) -> np.ndarray:
    from PIL import Image

    h, w = size
    if array.shape[:2] == (h, w):
        return array
    resample = Image.NEAREST if nearest else Image.BILINEAR
    if array.dtype == np.uint8:
        return np.asarray(Image.fromarray(array).resize((w, h), resample))
    # Labels (int16) and depth (float32) go through 32-bit modes, which PIL resizes losslessly.
    mode = "F" if array.dtype.kind == "f" else "I"
    conv = array.astype(np.float32 if mode == "F" else np.int32)
    return np.asarray(Image.fromarray(conv, mode).resize((w, h), resample)).astype(array.dtype)


def _letterbox_like(array: np.ndarray, transform, fill) -> np.ndarray:
    """A label or depth map placed as ``transform`` placed the image: nearest resize, ``fill`` around."""
    x0, y0, w, h = transform.region
    out = np.full((transform.input_size, transform.input_size), fill, array.dtype)
    out[y0:y0 + h, x0:x0 + w] = _resize(array, (h, w), nearest=True)
    return out


class GraspDataset(Dataset):
    """Samples of ``split`` ("scene", "instance", "category", "category_task", or an imported
    dataset's own split names), ``side`` "train" / "test" (imported: also "val").

    ``image_size`` resizes images (and grasps), as ``fit`` says (module docstring); ``map_size``
    adds codec target maps; ``templates`` "train" or "heldout" picks the instruction templates;
    ``seed`` fixes instruction and augmentation draws. On the train side call :meth:`set_epoch`
    each epoch for new instructions and augmentations; other sides always give the same
    instruction per sample.
    """

    def __init__(self, root: str | os.PathLike, split: str = "scene", side: str = "train",
                 image_size: int | Sequence[int] | None = None, map_size: int | Sequence[int] | None = None,
                 codec: GraspMapCodec | None = None, templates: str = "train", seed: int = 0,
                 augment: Augment | None = None, with_masks: bool = False, with_depth: bool = False,
                 verify: bool = True, fit: str = "stretch", sparse_angle: bool = False,
                 target_mask: bool = False, object_mask: bool = False, category_mask: bool = False) -> None:
        self.reader = DatasetReader(root, verify=verify)
        self.split, self.side, self.templates, self.seed = split, side, templates, seed
        self.items = self.reader.select(split, side)
        self.image_size = _size_pair(image_size)
        self.map_size = _size_pair(map_size)
        self.codec = codec or GraspMapCodec()
        self.augment = augment
        self.with_masks, self.with_depth = with_masks, with_depth
        self.sparse_angle, self.target_mask, self.object_mask = sparse_angle, target_mask, object_mask
        self.category_mask = category_mask
        self.epoch = 0
        check_choice(templates, TEMPLATE_SETS, "template set")
        check_choice(fit, FITS, "fit")
        if fit == "letterbox" and self.image_size is not None and self.image_size[0] != self.image_size[1]:
            raise GraspclipError(f"fit='letterbox' pads to a square; image_size {self.image_size} is not one")
        self.fit = fit
        if with_masks or target_mask or object_mask or category_mask:
            self._require_files(MASK_FILES, "with_masks" if with_masks else "target_mask" if target_mask
                                else "object_mask" if object_mask else "category_mask")
        if with_depth:
            self._require_files((DEPTH_FILE,), "with_depth")

    def _require_files(self, names: tuple[str, ...], option: str) -> None:
        """Imported scenes keep only what their source has: fail now, naming the file, not mid-epoch."""
        for s in self.items:
            for name in names:
                if not self.reader.has_file(s["scene"], name):
                    raise GraspclipError(
                        f"{option}=True needs {name} in every scene, but {self.reader.scene_path(s['scene'], name)} "
                        f"does not exist (the {self.split} split's {self.side} side of {self.reader.root}; "
                        f"manifest capabilities: {self.reader.manifest.get('capabilities', 'n/a')})")

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.items)

    def _epoch_key(self) -> int | None:
        return self.epoch if self.side == "train" else None

    def __getitem__(self, i: int) -> dict:
        s = self.items[i]
        sample = self.reader.sample(s, instruction_rng(self.seed, s["id"], self._epoch_key()), self.templates)
        image = self.reader.rgb(s["scene"])
        grasps: list[Grasp] = list(sample.grasps)
        need_labels = self.with_masks or ((self.target_mask or self.object_mask or self.category_mask)
                                          and self.map_size is not None)
        labels = [self.reader.instance_seg(s["scene"]), self.reader.part_seg(s["scene"])] if need_labels else []
        depth = self.reader.depth(s["scene"]) if self.with_depth else None
        applied = None
        if self.augment is not None:
            key = [self.seed, AUGMENT_STREAM, s["id"], self.epoch]
            image, grasps, labels, depth, draw = self.augment(np.random.default_rng(key), image, grasps, labels, depth)
            applied = draw.to_dict()
        h0, w0 = image.shape[:2]
        transform = None
        if self.fit == "letterbox" and self.image_size is not None:
            image, transform = letterbox(image, self.image_size[0])
            labels = [_letterbox_like(m, transform, LABEL_FILL) for m in labels]
            depth = None if depth is None else _letterbox_like(depth, transform, DEPTH_FILL)
            grasps = [transform.to_input(g) for g in grasps]
        elif self.image_size is not None and self.image_size != (h0, w0):
            h, w = self.image_size
            image = _resize(image, (h, w), nearest=False)
            labels = [_resize(m, (h, w), nearest=True) for m in labels]
            depth = None if depth is None else _resize(depth, (h, w), nearest=True)
            grasps = [g.scaled(w / w0, h / h0) for g in grasps]
        h, w = image.shape[:2]
        item = {
            "image": torch.from_numpy(np.array(image, np.uint8)).permute(2, 0, 1).float().div_(255.0),
            "instruction": sample.instruction,
            "grasps": torch.tensor(np.array([g.to_array() for g in grasps]).reshape(-1, 5), dtype=torch.float32),
            "meta": {**sample.meta, "augment": applied},
        }
        if self.map_size is not None:
            maps = self.codec.encode(grasps, (h, w), self.map_size, sparse_angle=self.sparse_angle)
            item["maps"] = {"quality": torch.from_numpy(maps["quality"])[None],
                            "width": torch.from_numpy(maps["width"])[None]}
            angle = "angle_index" if self.sparse_angle else "angle"
            item["maps"][angle] = torch.from_numpy(maps[angle])
            if self.target_mask:
                from .regions import target_part_mask

                parts = target_part_mask(labels[0], labels[1], sample.meta, self.reader.ontology)
                share = _resize(parts.astype(np.float32), self.map_size, nearest=False)
                item["maps"]["target"] = torch.from_numpy(np.clip(share, 0.0, 1.0))[None]
            if self.object_mask:
                from .regions import target_object_mask

                objects = target_object_mask(labels[0], sample.meta)
                share = _resize(objects.astype(np.float32), self.map_size, nearest=False)
                item["maps"]["object"] = torch.from_numpy(np.clip(share, 0.0, 1.0))[None]
            if self.category_mask:
                from .regions import category_map

                cats = category_map(labels[0], self.reader.annotations[s["scene"]]["objects"],
                                    self.reader.ontology.categories)
                item["maps"]["category"] = torch.from_numpy(_resize(cats, self.map_size, nearest=True))
        if self.with_masks:
            item["instance"] = torch.from_numpy(labels[0].astype(np.int64))
            item["part"] = torch.from_numpy(labels[1].astype(np.int64))
        if self.with_depth:
            item["depth"] = torch.from_numpy(np.array(depth, np.float32))[None]
        if transform is not None:
            item["letterbox"] = transform
        return item


def collate_grasp_batch(items: Sequence[dict]) -> dict:
    """Stack images, maps, masks and depth; keep instructions, grasps (varying N), meta and
    letterbox transforms as lists."""
    if not items:
        raise ValueError("cannot collate an empty batch")
    batch = {
        "image": torch.stack([it["image"] for it in items]),
        "instruction": [it["instruction"] for it in items],
        "grasps": [it["grasps"] for it in items],
        "meta": [it["meta"] for it in items],
    }
    if "letterbox" in items[0]:
        batch["letterbox"] = [it["letterbox"] for it in items]
    if "maps" in items[0]:
        batch["maps"] = {k: torch.stack([it["maps"][k] for it in items]) for k in items[0]["maps"]
                         if k != "angle_index"}
        if "angle_index" in items[0]["maps"]:  # (pixel, bin) rows: pixels offset per sample
            _, h, w = items[0]["maps"]["quality"].shape
            batch["maps"]["angle_index"] = _batch_angle_index([it["maps"]["angle_index"] for it in items], h * w)
    for key in ("instance", "part", "depth"):
        if key in items[0]:
            batch[key] = torch.stack([it[key] for it in items])
    return batch


def _batch_angle_index(per_sample: Sequence[torch.Tensor], pixels: int) -> torch.Tensor:
    """Per-sample (pixel, bin) rows -> batch rows: sample b's pixels come after the b * ``pixels``
    of the samples before it, as in a flattened (B, h, w) mask."""
    rows = [index + torch.tensor([b * pixels, 0], dtype=index.dtype) for b, index in enumerate(per_sample)]
    return torch.cat(rows) if rows else torch.zeros((0, 2), dtype=torch.long)
