"""The derived parts of an imported dataset's index, recomputed after every edit.

:func:`rebuild` re-derives the version-1 ``tasks`` of each line from its grasp records, the
labelled ``object`` / ``task_only`` samples, ``test_of``, the manifest's ``library``, ``counts``
and ``capabilities``; :func:`check_splits` looks for leakage in the imported splits.
"""

from __future__ import annotations

from collections import Counter

from ..splits import object_sample_targets
from ..store import KIND_OBJECT, KIND_TASK_ONLY, TASK_KINDS, Dataset, records, require_imported


def rebuild(ds: Dataset, ontology) -> None:
    """Re-derive every line's ``tasks``, the labelled samples, ``test_of``, counts and capabilities."""
    require_imported(ds, "rebuilding the index")
    for line in ds.annotations:
        line["tasks"] = _task_entries(line, ontology)
    base = [s for s in ds.samples if s["kind"] not in TASK_KINDS]
    labelled = [s for line in ds.annotations for s in _task_samples(line, _scene_sides(base, line["scene"]))]
    ds.samples = [{**s, "id": i} for i, s in enumerate(base + labelled)]
    _refresh_test_of(ds)
    ds.manifest["library"] = library_summary(ds)
    ds.manifest["counts"] = summarize(ds)
    caps = ds.manifest.setdefault("capabilities", {})
    caps["task_labels"] = any(line["tasks"] for line in ds.annotations)


def _task_entries(line: dict, ontology) -> list[dict]:
    """Version-1 ``tasks``: per (object, task) the positive grasps labelled with the task.

    Only objects of an ontology category count: a version-1 reader draws the instruction from
    the ontology's templates with the category's name.
    """
    out: dict[tuple[int, str], list] = {}
    cats = {o["index"]: o["category"] for o in line["objects"]}
    for rec in line.get("grasps", []):
        if rec["negative"] or cats.get(rec["object"]) not in ontology.categories:
            continue
        for task in rec["tasks"]:
            out.setdefault((rec["object"], task), []).append(list(rec["rect"]))
    return [{"object": o, "task": t, "grasps": rows} for (o, t), rows in sorted(out.items())]


def _scene_sides(samples: list[dict], scene: int) -> dict[str, str]:
    """The side of each split on which all the scene's dataset samples agree (labels inherit it)."""
    sides: dict[str, set] = {}
    for s in samples:
        if s["scene"] == scene:
            for split, side in s["splits"].items():
                sides.setdefault(split, set()).add(side)
    return {split: next(iter(v)) for split, v in sides.items() if len(v) == 1}


def _task_samples(line: dict, splits: dict[str, str]) -> list[dict]:
    """Object samples as a generated dataset's (:func:`~graspclip.data.splits.object_sample_targets`),
    then one task-only sample per task."""
    cats = {o["index"]: o["category"] for o in line["objects"]}
    valid = [(entry["object"], entry["task"]) for entry in line["tasks"]]
    rows = [{"scene": line["scene"], "kind": KIND_OBJECT, "task": task, "objects": objs, "splits": dict(splits)}
            for task, objs in object_sample_targets({o: cats[o] for o, _ in valid}, valid)]
    by_task: dict[str, list[int]] = {}
    for o, task in valid:
        by_task.setdefault(task, []).append(o)
    for task, objs in by_task.items():
        rows.append({"scene": line["scene"], "kind": KIND_TASK_ONLY, "task": task, "objects": sorted(objs),
                     "splits": dict(splits)})
    return rows


def _refresh_test_of(ds: Dataset) -> None:
    test_of: dict[int, set] = {}
    for s in ds.samples:
        for split, side in s["splits"].items():
            if side == "test":
                test_of.setdefault(s["scene"], set()).add(split)
    order = list(ds.manifest.get("splits", {}))
    for line, entry in zip(ds.annotations, ds.manifest["scenes"]):
        names = sorted(test_of.get(line["scene"], ()), key=lambda n: order.index(n) if n in order else len(order))
        line["test_of"] = entry["test_of"] = names


def _dist(values: list[int]) -> dict:
    return {"min": min(values), "mean": sum(values) / len(values), "max": max(values)} if values else \
        {"min": 0, "mean": 0.0, "max": 0}


def library_summary(ds: Dataset) -> dict:
    """The manifest's ``library`` (the keys ``graspclip data stats`` prints) for an imported dataset."""
    objects = [(o["instance_id"], o["category"]) for line in ds.annotations for o in line["objects"]]
    per_object = Counter((line["scene"], r["object"]) for line in ds.annotations for r in records(line)
                         if not r["negative"])
    pairs = {(line["objects"][e["object"]]["category"], e["task"]) for line in ds.annotations for e in line["tasks"]}
    return {"categories": len({c for _, c in objects}), "instances": len({i for i, _ in objects}),
            "tasks": len({t for _, t in pairs}), "templates": 0, "heldout_templates": 0, "parts": 0,
            "grasps_per_instance": _dist([per_object.get((line["scene"], o["index"]), 0)
                                          for line in ds.annotations for o in line["objects"]]),
            "category_pairs": len(pairs)}


def summarize(ds: Dataset) -> dict:
    """Counts stored in the manifest: scenes, samples by kind and split side, grasps by label state."""
    recs = [r for line in ds.annotations for r in records(line)]
    splits = {}
    for name, spec in ds.manifest.get("splits", {}).items():
        sides = Counter(s["splits"].get(name) for s in ds.samples)
        splits[name] = {side: sides.get(side, 0) for side in spec["sides"]}
    return {"scenes": len(ds.annotations), "objects": sum(len(a["objects"]) for a in ds.annotations),
            "samples": len(ds.samples), "samples_by_kind": dict(sorted(Counter(s["kind"] for s in ds.samples).items())),
            "grasps": {"positive": sum(not r["negative"] for r in recs), "negative": sum(r["negative"] for r in recs),
                       "with_tasks": sum(bool(r["tasks"]) for r in recs)},
            "splits": splits}


def check_splits(ds: Dataset) -> list[str]:
    """Leakage in an imported dataset's splits (empty: none): for object-wise splits no object group
    (``group`` of the scene) on two sides; for every split, each declared side's samples exist."""
    problems = []
    groups = {line["scene"]: line.get("group") for line in ds.annotations}
    for name, spec in ds.manifest.get("splits", {}).items():
        sides: dict[str, set] = {}
        for s in ds.samples:
            side = s["splits"].get(name)
            if side is not None:
                if side not in spec["sides"]:
                    problems.append(f"sample {s['id']}: side {side!r} is not one of {name}'s {spec['sides']}")
                sides.setdefault(side, set()).add(s["scene"])
        if not sides:
            problems.append(f"the {name} split has no samples")
        if name == "object_wise":
            seen: dict[str, str] = {}
            for side, scenes in sorted(sides.items()):
                for k in sorted(scenes):
                    g = groups.get(k)
                    if g is not None and seen.setdefault(g, side) != side:
                        problems.append(f"object_wise: object group {g!r} is on both {seen[g]} and {side}")
    return problems
