"""Reading a generated dataset without torch: the index, checked scene files, instructions.

The ground truth of a sample is the union of the valid grasps (visible, collision free, on a part
the task needs) of its targets: for an object instruction the named object, for a task-only one
every object in the scene with a valid grasp for the task. Instructions are drawn from the
ontology's templates when a sample is read, never stored: training draws a fresh one each epoch
from the training templates, evaluation a fixed one per sample (``seed``), optionally from the
held-out templates only (``templates="heldout"``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import DataError, GraspclipError
from ..grasp import Grasp
from . import format as fmt
from .splits import SIDES, SPLITS

TEMPLATE_SETS = ("train", "heldout")
INSTRUCTION_STREAM = 11  # random streams under the dataset seed (cf. splits.*_STREAM)
AUGMENT_STREAM = 12


def check_choice(value: str, choices: tuple[str, ...], what: str) -> None:
    if value not in choices:
        raise GraspclipError(f"unknown {what} {value!r}; choose one of {', '.join(choices)}")


@dataclass(frozen=True)
class Sample:
    """One (scene, targets, task, instruction) with its ground truth, in the stored image's pixels."""

    id: int
    scene: int
    scene_id: str
    kind: str  # "object" | "task_only"
    task: str
    objects: tuple[int, ...]  # target object indices (one for object instructions)
    instance_ids: tuple[str, ...]
    categories: tuple[str, ...]
    grasps: tuple[Grasp, ...]
    template_id: str
    instruction: str
    image_path: Path

    @property
    def meta(self) -> dict:
        return {"sample_id": self.id, "scene": self.scene, "scene_id": self.scene_id, "kind": self.kind,
                "task": self.task, "template_id": self.template_id,
                "target_instance": self.instance_ids[0], "target_category": self.categories[0],
                "targets": [{"index": o, "instance_id": i, "category": c}
                            for o, i, c in zip(self.objects, self.instance_ids, self.categories)]}


class DatasetReader:
    """A generated dataset's index, verified against its manifest; scene files read on demand.

    With ``verify`` every file read is checked against the sha256 in the manifest, so a corrupt
    file raises :class:`DataError` naming it rather than training on garbage.
    """

    def __init__(self, root: str | os.PathLike, verify: bool = True) -> None:
        self.root = Path(root)
        self.verify = verify
        self.manifest = fmt.read_manifest(self.root)
        files = self.manifest["files"]
        self.annotations = list(fmt.read_jsonl(self.root / fmt.ANNOTATIONS, files[fmt.ANNOTATIONS]))
        self.samples = list(fmt.read_jsonl(self.root / fmt.SAMPLES, files[fmt.SAMPLES]))
        self._scenes = {e["id"]: e for e in self.manifest["scenes"]}
        if [a["scene"] for a in self.annotations] != list(range(len(self.manifest["scenes"]))):
            raise DataError(f"corrupt dataset file {self.root / fmt.ANNOTATIONS}: scenes are not in order 0..n-1")
        self._grasps = [{(t["object"], t["task"]): t["grasps"] for t in a["tasks"]} for a in self.annotations]

    @cached_property
    def ontology(self):
        from ..ontology import load_ontology

        return load_ontology()

    @property
    def image_size(self) -> int:
        return int(self.manifest["config"]["image_size"])

    # ---- the index ------------------------------------------------------------------------
    def select(self, split: str, side: str) -> list[dict]:
        check_choice(split, SPLITS, "split")
        check_choice(side, SIDES, "side")
        return [s for s in self.samples if s["splits"].get(split) == side]

    def ground_truth(self, sample: dict) -> list[Grasp]:
        """The union of the valid grasps of the sample's targets for its task."""
        table = self._grasps[sample["scene"]]
        out = []
        for o in sample["objects"]:
            try:
                rows = table[(o, sample["task"])]
            except KeyError:
                raise DataError(f"corrupt dataset: sample {sample['id']} in {self.root / fmt.SAMPLES} names "
                                f"(object {o}, task {sample['task']!r}), absent from scene {sample['scene']}") from None
            out.extend(Grasp.from_array(r) for r in rows)
        return out

    def instruction(self, sample: dict, rng: np.random.Generator, templates: str = "train") -> tuple[str, str]:
        check_choice(templates, TEMPLATE_SETS, "template set")
        category = None
        if sample["kind"] == "object":
            category = self.annotations[sample["scene"]]["objects"][sample["objects"][0]]["category"]
        return self.ontology.sample_instruction(rng, sample["task"], category, heldout=templates == "heldout")

    def sample(self, sample: dict, rng: np.random.Generator, templates: str = "train") -> Sample:
        ann = self.annotations[sample["scene"]]
        objs = [ann["objects"][o] for o in sample["objects"]]
        template_id, text = self.instruction(sample, rng, templates)
        return Sample(int(sample["id"]), int(sample["scene"]), ann["id"], sample["kind"], sample["task"],
                      tuple(sample["objects"]), tuple(o["instance_id"] for o in objs),
                      tuple(o["category"] for o in objs), tuple(self.ground_truth(sample)), template_id, text,
                      self.scene_path(sample["scene"], "rgb.png"))

    # ---- scene files ----------------------------------------------------------------------
    def scene_path(self, scene: int, name: str) -> Path:
        return fmt.scene_dir(self.root, scene) / name

    def _sha(self, scene: int, name: str) -> str | None:
        return self._scenes[fmt.scene_id(scene)]["sha256"][name] if self.verify else None

    def rgb(self, scene: int) -> np.ndarray:
        return fmt.read_rgb(self.scene_path(scene, "rgb.png"), self._sha(scene, "rgb.png"))

    def depth(self, scene: int) -> np.ndarray:
        return fmt.read_depth(self.scene_path(scene, "depth.png"), self._sha(scene, "depth.png"))

    def instance_seg(self, scene: int) -> np.ndarray:
        return fmt.read_labels(self.scene_path(scene, "instance.png"), self._sha(scene, "instance.png"))

    def part_seg(self, scene: int) -> np.ndarray:
        return fmt.read_labels(self.scene_path(scene, "part.png"), self._sha(scene, "part.png"))

    def scene_meta(self, scene: int) -> dict:
        return fmt.read_json(self.scene_path(scene, fmt.SCENE_META), self._sha(scene, fmt.SCENE_META))

    def verify_all(self) -> int:
        """Check every file of every scene against the manifest; returns the number checked."""
        n = 0
        for entry in self.manifest["scenes"]:
            for name, sha in entry["sha256"].items():
                path = fmt.scene_dir(self.root, int(entry["id"])) / name
                if fmt.sha256_file(path) != sha:
                    raise DataError(f"corrupt dataset file {path}: its sha256 does not match the manifest")
                n += 1
        return n


def instruction_rng(seed: int, sample_id: int, epoch: int | None = None) -> np.random.Generator:
    """Evaluation (``epoch=None``): one fixed draw per sample; training: a new draw per epoch."""
    key = [seed, INSTRUCTION_STREAM, sample_id] + ([] if epoch is None else [epoch])
    return np.random.default_rng(key)


def iter_samples(root: str | os.PathLike, split: str = "scene", side: str = "test", templates: str = "train",
                 seed: int = 0, verify: bool = True) -> Iterator[Sample]:
    """The samples of one split side with fixed instructions, for evaluation code (no torch).

    Images are not loaded; read ``sample.image_path`` (or :meth:`DatasetReader.rgb`) as needed.
    """
    reader = DatasetReader(root, verify=verify)
    for s in reader.select(split, side):
        yield reader.sample(s, instruction_rng(seed, s["id"]), templates)
