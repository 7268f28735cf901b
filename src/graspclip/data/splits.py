"""The four generalisation splits of the paper, as deterministic functions of a seed.

Three things are drawn, in this order, before any scene is rendered:

1. a :class:`Partition` (what each split holds out): instances, categories, (category, task) pairs;
2. a :class:`ScenePlan` per scene (its composition and the splits it tests), so that no rendering
   is wasted: a scene is drawn to be a test scene of one split (rarely two, or none) and is then a
   training scene of every other split, which its composition is built to allow;
3. after rendering, the samples of each scene and the side (train / test) of each split they are on
   (:func:`assign_samples`), from the valid grasps the scene actually has.

The leakage rules (tests check each one on generated data):

* ``scene``: train and test scenes are disjoint; every instance of a test scene is in a train scene.
* ``instance``: no train scene contains a held-out instance, not even as a distractor; test samples
  target held-out instances (task-only: a held-out instance is among the valid objects).
* ``category``: task-only instructions only, in train and test; no train scene contains a held-out
  category; in a test sample a held-out category object in the scene affords the task.
* ``category_task``: no train sample's ground truth involves a held-out (category, task) pair, as
  target or (task-only) as another valid object; test samples are exactly held-out pairs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

import numpy as np

SPLITS = ("scene", "instance", "category", "category_task")
SIDES = ("train", "test")
TRAIN_ONLY = "train"  # the purpose of a scene that is a test scene of no split
KINDS = ("object", "task_only")

TEST_FRACTION = 0.2  # the paper: 80 % train / 20 % test at every level of generalisation
MIN_OBJECTS, MAX_OBJECTS = 1, 6
MIN_HEAVY_OBJECTS = 2  # one object cannot be cluttered
CLUTTERS = ("light", "heavy")

# Independent random streams under one user seed, so changing one draw never shifts another.
PARTITION_STREAM, PLAN_STREAM, RENDER_STREAM = 1, 2, 3


@dataclass(frozen=True)
class Partition:
    """What the instance, category and category-task splits hold out (the scene split holds out scenes)."""

    heldout_instances: tuple[str, ...]
    heldout_categories: tuple[str, ...]
    heldout_pairs: tuple[tuple[str, str], ...]

    def to_dict(self) -> dict:
        return {"heldout_instances": list(self.heldout_instances),
                "heldout_categories": list(self.heldout_categories),
                "heldout_pairs": [list(p) for p in self.heldout_pairs]}

    @classmethod
    def from_dict(cls, d: Mapping) -> "Partition":
        return cls(tuple(d["heldout_instances"]), tuple(d["heldout_categories"]),
                   tuple((str(c), str(t)) for c, t in d["heldout_pairs"]))


def make_partition(seed: int, instances: Mapping[str, str], tasks_for: Mapping[str, Sequence[str]],
                   fraction: float = TEST_FRACTION) -> Partition:
    """Draw the held-out sets from ``seed``.

    ``instances`` maps instance id -> category, ``tasks_for`` category -> afforded tasks.

    * categories: ``fraction`` of them, each chosen only if every task it affords stays afforded
      by some seen category (a task-only test instruction must name a task the model was taught);
    * instances: one of every seen category that has two or more, so the instance test covers every
      category it can, then more at random up to ``fraction`` of the seen categories' instances,
      never the last instance of a category (the category must stay seen);
    * pairs: ``fraction`` of the seen categories' (category, task) pairs, each chosen only if its
      category keeps another task and its task another category.
    """
    rng = np.random.default_rng([seed, PARTITION_STREAM])
    categories = sorted(tasks_for)
    by_category: dict[str, list[str]] = {c: [] for c in categories}
    for iid, cat in sorted(instances.items()):
        if cat not in by_category:
            raise ValueError(f"instance {iid} has category {cat!r}, which affords no tasks")
        by_category[cat].append(iid)

    # Categories.
    n_cat = round(fraction * len(categories))
    held_cats: list[str] = []
    all_tasks = sorted({t for c in categories for t in tasks_for[c]})
    task_support = {t: {c for c in categories if t in tasks_for[c]} for t in all_tasks}
    for c in rng.permutation(categories):
        if len(held_cats) >= n_cat:
            break
        if all(len(task_support[t] - set(held_cats) - {c}) >= 1 for t in tasks_for[c]):
            held_cats.append(str(c))
    seen_cats = [c for c in categories if c not in held_cats]

    # Instances.
    seen_instances = [i for c in seen_cats for i in by_category[c]]
    n_inst = round(fraction * len(seen_instances))
    remaining = {c: list(by_category[c]) for c in seen_cats}
    held_inst: list[str] = []
    for c in rng.permutation(seen_cats):
        if len(remaining[c]) >= 2:
            pick = str(rng.choice(remaining[c]))
            remaining[c].remove(pick)
            held_inst.append(pick)
    extra = [i for c in seen_cats for i in remaining[c]]
    for i in rng.permutation(extra) if extra else []:
        if len(held_inst) >= n_inst:
            break
        c = instances[str(i)]
        if len(remaining[c]) >= 2:
            remaining[c].remove(str(i))
            held_inst.append(str(i))

    # (category, task) pairs among the seen categories.
    pairs = [(c, t) for c in seen_cats for t in sorted(tasks_for[c])]
    n_pairs = round(fraction * len(pairs))
    kept_tasks = {c: set(tasks_for[c]) for c in seen_cats}
    kept_cats: dict[str, set[str]] = {}
    for c, t in pairs:
        kept_cats.setdefault(t, set()).add(c)
    held_pairs: list[tuple[str, str]] = []
    for k in rng.permutation(len(pairs)) if pairs else []:
        if len(held_pairs) >= n_pairs:
            break
        c, t = pairs[int(k)]
        if len(kept_tasks[c]) >= 2 and len(kept_cats[t]) >= 2:
            kept_tasks[c].discard(t)
            kept_cats[t].discard(c)
            held_pairs.append((c, t))
    return Partition(tuple(sorted(held_inst)), tuple(sorted(held_cats)), tuple(sorted(held_pairs)))


# ---- sample assignment ------------------------------------------------------------------------
@dataclass(frozen=True)
class SceneObjects:
    """What :func:`scene_samples` needs of a scene: the splits it tests, objects, tasks with grasps."""

    index: int
    test_of: frozenset[str]  # the splits whose test side this scene is on (empty: training only)
    instance_ids: tuple[str, ...]
    categories: tuple[str, ...]
    valid: frozenset[tuple[int, str]]  # (object index, task) pairs with at least one valid grasp


def object_sample_targets(categories: Mapping[int, str], valid: Iterable[tuple[int, str]]) -> list[tuple[str, list[int]]]:
    """(task, target objects) of a scene's object samples: one per (category, task) with valid
    grasps, in the order of each category's first object, then of the tasks; the targets are every
    object of the category with grasps for the task. ``categories`` maps object index -> category;
    ``valid`` holds (object index, task) pairs."""
    valid = set(valid)
    tasks = sorted({t for _, t in valid})
    order = sorted(categories)
    out = []
    for c in dict.fromkeys(categories[o] for o in order):
        same = [o for o in order if categories[o] == c]
        for t in tasks:
            objs = [o for o in same if (o, t) in valid]
            if objs:
                out.append((t, objs))
    return out


def scene_samples(scene: SceneObjects, partition: Partition) -> list[dict]:
    """The samples of one scene with their side in each split that uses them.

    Object samples: one per (category, task) with valid grasps; an instruction names a category, not
    an instance, so its targets are every object of that category with valid grasps for the task
    (two forks: either one serves "use the fork to eat"). Task-only samples: one per task with
    valid grasps on some object; their targets are all those objects. Each sample is a dict with
    ``scene, kind, task, objects, splits`` (split -> side, only for the splits that use it).
    A scene on the train side of a split it cannot serve (it holds something that split holds
    out) would be a planning bug; its samples are then simply left out of that split.
    """
    h_inst, h_cat, h_pair = (set(partition.heldout_instances), set(partition.heldout_categories),
                             set(partition.heldout_pairs))
    unknown = set(scene.test_of) - set(SPLITS)
    if unknown:
        raise ValueError(f"scene {scene.index} tests unknown splits {sorted(unknown)}")
    tasks = sorted({t for _, t in scene.valid})
    drafts: list[tuple[str, str, list[int]]] = []
    for task, objs in object_sample_targets(dict(enumerate(scene.categories)), scene.valid):
        drafts.append(("object", task, objs))
    for t in tasks:
        drafts.append(("task_only", t, sorted(o for o, t2 in scene.valid if t2 == t)))

    has_h_inst = any(i in h_inst for i in scene.instance_ids)
    has_h_cat = any(c in h_cat for c in scene.categories)
    samples = []
    for kind, task, objs in drafts:
        insts = {scene.instance_ids[o] for o in objs}
        cats = {scene.categories[o] for o in objs}
        pairs = {(scene.categories[o], task) for o in objs}
        sides: dict[str, str] = {"scene": "test" if "scene" in scene.test_of else "train"}
        if "instance" in scene.test_of:
            if insts & h_inst:
                sides["instance"] = "test"
        elif not has_h_inst:
            sides["instance"] = "train"
        if kind == "task_only":
            if "category" in scene.test_of:
                if cats & h_cat:
                    sides["category"] = "test"
            elif not has_h_cat:
                sides["category"] = "train"
        if "category_task" in scene.test_of:
            if pairs <= h_pair:
                sides["category_task"] = "test"
        elif not pairs & h_pair:
            sides["category_task"] = "train"
        samples.append({"scene": scene.index, "kind": kind, "task": task, "objects": objs,
                        "splits": {s: sides[s] for s in SPLITS if s in sides}})
    return samples


def assign_samples(scenes: Iterable[SceneObjects], partition: Partition) -> list[dict]:
    """All samples of all scenes, numbered in scene order (ids are positions in samples.jsonl)."""
    out = []
    for scene in scenes:
        for s in scene_samples(scene, partition):
            out.append({"id": len(out), **s})
    return out


def count_sides(samples: Iterable[dict]) -> dict[str, dict[str, int]]:
    counts = {s: {side: 0 for side in SIDES} for s in SPLITS}
    for sample in samples:
        for split, side in sample["splits"].items():
            counts[split][side] += 1
    return counts


# ---- scene plans ------------------------------------------------------------------------------
@dataclass(frozen=True)
class ScenePlan:
    index: int
    test_of: tuple[str, ...]  # in SPLITS order; () for a scene that is training data of every split
    instance_ids: tuple[str, ...]
    clutter: str
    seed: int  # the seed handed to the scene generator

    @property
    def purpose(self) -> str:
        """A readable name: "train", a split name, or "scene+category_task"."""
        return "+".join(self.test_of) or TRAIN_ONLY

    def to_dict(self) -> dict:
        return {"index": self.index, "test_of": list(self.test_of), "instance_ids": list(self.instance_ids),
                "clutter": self.clutter, "seed": self.seed}

    @classmethod
    def from_dict(cls, d: Mapping) -> "ScenePlan":
        return cls(int(d["index"]), tuple(d["test_of"]), tuple(d["instance_ids"]), str(d["clutter"]),
                   int(d["seed"]))


def render_seed(seed: int, index: int) -> int:
    return int(np.random.SeedSequence([seed, RENDER_STREAM, index]).generate_state(1)[0])


# Scene-split test scenes hold only seen instances, so they can hold the category-task split's
# held-out pairs too: one scene then tests both splits. Category-task test scenes give few test
# samples each (only the held-out pairs count), and without this sharing the four splits could
# not all reach 20 % test: each scene can be test data only once otherwise.
SHARED_TEST = ("scene", "category_task")


@dataclass
class _Planner:
    seed: int
    partition: Partition
    instances: Mapping[str, str]
    tasks_for: Mapping[str, Sequence[str]]
    clutter_mix: float
    counts: dict = field(default_factory=lambda: {s: {side: 0 for side in SIDES} for s in SPLITS})
    seen_in_train: set = field(default_factory=set)  # pool instances placed in a scene-split train scene

    def __post_init__(self) -> None:
        h_inst, h_cat = set(self.partition.heldout_instances), set(self.partition.heldout_categories)
        ids = sorted(self.instances)
        self.pool = [i for i in ids if i not in h_inst and self.instances[i] not in h_cat]
        self.pool_set = set(self.pool)
        self.pair_categories = {c for c, _ in self.partition.heldout_pairs}
        self.special = {
            "instance": sorted(h_inst),
            "category": [i for i in ids if self.instances[i] in h_cat],
            "category_task": [i for i in self.pool if self.instances[i] in self.pair_categories],
        }

    def _share(self, split: str) -> float:
        train, test = self.counts[split]["train"], self.counts[split]["test"]
        return test / (train + test) if train + test else 0.0

    def _candidates(self, test_of: tuple[str, ...]) -> tuple[list[str], list[str]]:
        """(instances the scene should mostly hold, instances allowed as the rest)."""
        if not test_of:
            return [], self.pool
        if "scene" in test_of:
            seen = sorted(self.seen_in_train)
            if "category_task" in test_of:
                return [i for i in seen if self.instances[i] in self.pair_categories], seen
            return [], seen
        return self.special[test_of[0]], self.pool

    def _feasible(self, test_of: tuple[str, ...]) -> bool:
        special, rest = self._candidates(test_of)
        return bool(special) if test_of and test_of != ("scene",) else bool(rest)

    def _choose(self) -> tuple[str, ...]:
        for share, _, split in sorted((self._share(s), k, s) for k, s in enumerate(SPLITS)):
            if share >= TEST_FRACTION:
                break
            if split in SHARED_TEST:
                other = SHARED_TEST[1 - SHARED_TEST.index(split)]
                if self._share(other) < TEST_FRACTION and self._feasible(SHARED_TEST):
                    return SHARED_TEST
            if self._feasible((split,)):
                return (split,)
        return ()

    def _expected(self, index: int, test_of: tuple[str, ...], ids: Sequence[str]) -> list[dict]:
        """Samples the scene would give if every afforded (object, task) kept a valid grasp."""
        cats = tuple(self.instances[i] for i in ids)
        valid = frozenset((o, t) for o, c in enumerate(cats) for t in self.tasks_for[c])
        return scene_samples(SceneObjects(index, frozenset(test_of), tuple(ids), cats, valid), self.partition)

    def plan(self, index: int) -> ScenePlan:
        rng = np.random.default_rng([self.seed, PLAN_STREAM, index])
        test_of = self._choose()
        clutter = CLUTTERS[1] if rng.random() < self.clutter_mix else CLUTTERS[0]
        lo = MIN_HEAVY_OBJECTS if clutter == "heavy" else MIN_OBJECTS
        n = int(rng.integers(lo, MAX_OBJECTS + 1))
        special, rest = self._candidates(test_of)
        # Test scenes hold mostly the held-out kind (at least all but one object), so that few
        # scenes are needed; the others are distractors every split has seen in training.
        k = min(int(rng.integers(max(1, n - 1), n + 1)), len(special)) if special else 0
        ids = [str(i) for i in rng.choice(special, size=k, replace=False)] if k else []
        others = [i for i in rest if i not in ids]
        ids += [str(i) for i in rng.choice(others, size=min(n - k, len(others)), replace=False)]
        ids = [ids[j] for j in rng.permutation(len(ids))]
        if len(ids) < MIN_HEAVY_OBJECTS:  # too few candidates for the drawn size (early scenes)
            clutter = CLUTTERS[0]
        for sample in self._expected(index, test_of, ids):
            for split, side in sample["splits"].items():
                self.counts[split][side] += 1
        if "scene" not in test_of:
            self.seen_in_train.update(i for i in ids if i in self.pool_set)
        return ScenePlan(index, test_of, tuple(ids), clutter, render_seed(self.seed, index))


def plan_scenes(seed: int, n_scenes: int, partition: Partition, instances: Mapping[str, str],
                tasks_for: Mapping[str, Sequence[str]], clutter_mix: float = 0.5) -> list[ScenePlan]:
    """The composition and test role of every scene, drawn greedily so each split nears 80 / 20.

    Each next scene becomes a test scene of the split whose (expected) test share of samples is
    lowest, while that share is under :data:`TEST_FRACTION` (scene and category-task test scenes
    are shared when both need one); otherwise a training-only scene. A scene is on the train side
    of every split it does not test; its composition is drawn so that this is allowed (only the
    instance split's test scenes hold held-out instances, only the category split's hold held-out
    categories). The plan of scene i depends only on the seed and scenes < i, so a longer dataset
    with the same seed starts with the same scenes. Scene-split test scenes use only pool instances
    already placed in an earlier training scene: new layouts of seen instances.
    """
    if not 0.0 <= clutter_mix <= 1.0:
        raise ValueError(f"clutter_mix must be in [0, 1], got {clutter_mix}")
    planner = _Planner(seed, partition, instances, tasks_for, clutter_mix)
    if not planner.pool:
        raise ValueError("every instance is held out; the library is too small to split")
    return [planner.plan(i) for i in range(n_scenes)]


# ---- checking a dataset -----------------------------------------------------------------------
def check_leakage(manifest: Mapping, annotations: Sequence[Mapping], samples: Iterable[Mapping]) -> list[str]:
    """Every violation of the module's leakage rules in a generated dataset (empty: none).

    Works from the stored files alone (manifest partition, annotations.jsonl, samples.jsonl), so it
    also checks datasets written by other generator versions.
    """
    part = Partition.from_dict(manifest["partition"])
    h_inst, h_cat, h_pair = set(part.heldout_instances), set(part.heldout_categories), set(part.heldout_pairs)
    objs = {int(a["scene"]): a["objects"] for a in annotations}
    problems: list[str] = []
    scenes: dict[tuple[str, str], set[int]] = {(s, side): set() for s in SPLITS for side in SIDES}
    for sample in samples:
        k = int(sample["scene"])
        targets = [objs[k][o] for o in sample["objects"]]
        task = sample["task"]
        for split, side in sample["splits"].items():
            scenes[(split, side)].add(k)
            where = f"sample {sample['id']} ({split} {side}, scene {k})"
            if split == "instance" and side == "test" and not any(o["instance_id"] in h_inst for o in targets):
                problems.append(f"{where} targets no held-out instance")
            if split == "category":
                if sample["kind"] != "task_only":
                    problems.append(f"{where} is not a task-only instruction")
                if side == "test" and not any(o["category"] in h_cat for o in targets):
                    problems.append(f"{where}: no held-out category in the scene affords {task!r}")
            if split == "category_task":
                pairs = {(o["category"], task) for o in targets}
                if side == "train" and pairs & h_pair:
                    problems.append(f"{where}: ground truth involves held-out pairs {sorted(pairs & h_pair)}")
                if side == "test" and not pairs <= h_pair:
                    problems.append(f"{where}: pairs {sorted(pairs - h_pair)} are not held out")
    for split in SPLITS:
        for side in SIDES:
            if not scenes[(split, side)]:
                problems.append(f"the {split} split has no {side} samples")
        both = scenes[(split, "train")] & scenes[(split, "test")]
        if both:
            problems.append(f"the {split} split uses scenes {sorted(both)[:5]} for both train and test")
    for k in scenes[("instance", "train")]:
        if any(o["instance_id"] in h_inst for o in objs[k]):
            problems.append(f"instance split: train scene {k} holds a held-out instance")
    for k in scenes[("category", "train")]:
        if any(o["category"] in h_cat for o in objs[k]):
            problems.append(f"category split: train scene {k} holds a held-out category")
    seen = {o["instance_id"] for k in scenes[("scene", "train")] for o in objs[k]}
    for k in scenes[("scene", "test")]:
        unseen = {o["instance_id"] for o in objs[k]} - seen
        if unseen:
            problems.append(f"scene split: test scene {k} holds instances never in training: {sorted(unseen)}")
    return problems


# ---- which splits a dataset has ---------------------------------------------------------------
IMPORTED_MARK = "extension"  # manifest key that only imported datasets have (docs/importing.md)


def is_imported(manifest: Mapping) -> bool:
    return IMPORTED_MARK in manifest


def dataset_splits(manifest: Mapping) -> dict[str, tuple[str, ...]]:
    """Split name -> its sides: the four generated splits (train / test), or an imported dataset's
    own (``manifest["splits"]``, e.g. Cornell's image_wise / object_wise, OCID-VLG's with a val side)."""
    if is_imported(manifest):
        return {str(name): tuple(spec["sides"]) for name, spec in manifest.get("splits", {}).items()}
    return {split: SIDES for split in SPLITS}


def split_choice_error(splits: Mapping[str, Sequence[str]], split: str, side: str | None, where: str) -> str | None:
    """Why (``split``, ``side``) is not in ``splits`` (a :func:`dataset_splits` result), or None."""
    if split not in splits:
        names = ", ".join(splits) or "none"
        return f"unknown split {split!r} for {where}; it has {names}"
    if side is not None and side not in splits[split]:
        return f"the {split} split of {where} has no {side!r} side; it has {', '.join(splits[split])}"
    return None
