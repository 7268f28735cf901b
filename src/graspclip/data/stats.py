"""Dataset statistics: the paper's Table I, plus what the splits and scenes look like.

:func:`summarize` runs once at the end of generation and its result is stored in the manifest
(``counts``); :func:`dataset_stats` re-reads a dataset and :func:`format_table` prints it. An
imported dataset (docs/importing.md) has no Table I (no library, templates or partition): its
statistics are the source, image sizes, grasps, sample kinds, capabilities and its own splits
(:func:`imported_stats`), printed by the same :func:`format_table`.
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path
from typing import Iterable

from . import format as fmt
from .splits import SIDES, SPLITS, dataset_splits, is_imported

IMPORTED_SIDE_COLUMNS = ("train", "val", "test")  # the sides any imported split may have, in print order
MISSING = "-"  # a side the split does not have


def _dist(values: list[float]) -> dict:
    if not values:
        return {"min": 0, "mean": 0.0, "max": 0}
    return {"min": min(values), "mean": sum(values) / len(values), "max": max(values)}


def summarize(manifest: dict, annotations: list[dict], samples: Iterable[dict]) -> dict:
    """Counts over one dataset: scenes, samples and scenes per split side, objects, grasps."""
    samples = list(samples)
    per_split: dict[str, dict] = {}
    for split in SPLITS:
        entry = {}
        for side in SIDES:
            chosen = [s for s in samples if s["splits"].get(split) == side]
            kinds = Counter(s["kind"] for s in chosen)
            entry[side] = {"samples": len(chosen), "scenes": len({s["scene"] for s in chosen}),
                           "object_samples": kinds.get("object", 0), "task_only_samples": kinds.get("task_only", 0)}
        total = entry["train"]["samples"] + entry["test"]["samples"]
        entry["test_share"] = entry["test"]["samples"] / total if total else 0.0
        per_split[split] = entry
    n_objects = [len(a["objects"]) for a in annotations]
    valid = [len(t["grasps"]) for a in annotations for t in a["tasks"]]
    present = {o["instance_id"] for a in annotations for o in a["objects"]}
    return {
        "scenes": len(annotations),
        "samples": len(samples),
        "objects_per_scene": {**_dist(n_objects), "histogram": {str(k): v for k, v in sorted(Counter(n_objects).items())}},
        "clutter": dict(sorted(Counter(a["clutter"] for a in annotations).items())),
        "instances_in_scenes": len(present),
        "categories_in_scenes": len({o["category"] for a in annotations for o in a["objects"]}),
        "tasks_with_samples": len({s["task"] for s in samples}),
        "valid_grasps_per_object_task": _dist(valid),
        "splits": per_split,
    }


def dataset_stats(root: str | os.PathLike) -> dict:
    """Table I of a dataset on disk: its library summary, partition sizes and the counts
    (:func:`imported_stats` for an imported dataset)."""
    manifest = fmt.read_manifest(root)
    if is_imported(manifest):
        return imported_stats(root)
    annotations = list(fmt.read_jsonl(Path(root) / fmt.ANNOTATIONS, manifest["files"][fmt.ANNOTATIONS]))
    samples = list(fmt.read_jsonl(Path(root) / fmt.SAMPLES, manifest["files"][fmt.SAMPLES]))
    part = manifest["partition"]
    return {
        "root": str(root),
        "format_version": manifest["format_version"],
        "generator_version": manifest["generator_version"],
        "seed": manifest["seed"],
        "image_size": manifest["config"]["image_size"],
        "software": manifest.get("software", {}),  # absent from manifests written before it was recorded
        "library": manifest["library"],
        "heldout": {"instances": len(part["heldout_instances"]), "categories": len(part["heldout_categories"]),
                    "category_task_pairs": len(part["heldout_pairs"])},
        **summarize(manifest, annotations, samples),
    }


def imported_stats(root: str | os.PathLike) -> dict:
    """What an imported dataset holds: source, image sizes, objects, grasps, sample kinds, capabilities, splits."""
    from .reader import DatasetReader

    reader = DatasetReader(root)
    manifest, annotations, samples = reader.manifest, reader.annotations, reader.samples
    shapes = Counter(f"{w}x{h}" for h, w in (reader.image_shape(a["scene"]) for a in annotations))
    records = [r for a in annotations for r in a.get("grasps", [])]
    positives = Counter((r["object"], a["scene"]) for a in annotations for r in a.get("grasps", []) if not r["negative"])
    per_object = [positives.get((o["index"], a["scene"]), 0) for a in annotations for o in a["objects"]]
    n_objects = [len(a["objects"]) for a in annotations]
    splits = {}
    for name, sides in dataset_splits(manifest).items():
        entry: dict = {"rule": manifest["splits"][name].get("rule", ""), "sides": list(sides)}
        for side in sides:
            chosen = [s for s in samples if s["splits"].get(name) == side]
            entry[side] = {"samples": len(chosen), "scenes": len({s["scene"] for s in chosen})}
        splits[name] = entry
    return {
        "root": str(root),
        "format_version": manifest["format_version"],
        "generator_version": manifest["generator_version"],
        "extension": manifest["extension"],
        "source": manifest.get("source", {}).get("dataset"),
        "seed": manifest["seed"],
        "image_size": manifest["config"].get("image_size"),
        "image_shapes": dict(sorted(shapes.items())),
        "capabilities": manifest.get("capabilities", {}),
        "library": manifest.get("library", {}),
        "scenes": len(annotations),
        "samples": len(samples),
        "samples_by_kind": dict(sorted(Counter(s["kind"] for s in samples).items())),
        "samples_without_ground_truth": sum(not reader.ground_truth(s) for s in samples),
        "objects_per_scene": {**_dist(n_objects), "histogram": {str(k): v for k, v in sorted(Counter(n_objects).items())}},
        "clutter": dict(sorted(Counter(a["clutter"] for a in annotations).items())),
        "instances_in_scenes": len({o["instance_id"] for a in annotations for o in a["objects"]}),
        "categories_in_scenes": len({o["category"] for a in annotations for o in a["objects"]}),
        "grasps": {"positive": sum(not r["negative"] for r in records), "negative": sum(r["negative"] for r in records),
                   "with_tasks": sum(bool(r["tasks"]) for r in records), "positive_per_object": _dist(per_object)},
        "splits": splits,
    }


def _format_imported(stats: dict) -> str:
    caps = stats["capabilities"]
    g, per = stats["grasps"], stats["grasps"]["positive_per_object"]
    ops = stats["objects_per_scene"]
    rows = [
        ("Source", f"{stats['source']} ({stats['generator_version']}), seed {stats['seed']}"),
        ("Images", f"{stats['scenes']} ({', '.join(f'{k} px: {v}' for k, v in stats['image_shapes'].items())})"),
        ("Objects", f"{sum(int(k) * v for k, v in ops['histogram'].items())} ({stats['instances_in_scenes']} instances, "
                    f"{stats['categories_in_scenes']} categories), {ops['min']}-{ops['max']} per image"),
        ("Grasps", f"{g['positive']} positive, {g['negative']} negative, {g['with_tasks']} with task labels; "
                   f"{per['min']}-{per['max']} positive per object (mean {per['mean']:.1f})"),
        ("Samples", f"{stats['samples']}: " + ", ".join(f"{k} {v}" for k, v in stats["samples_by_kind"].items())
         + (f"; {stats['samples_without_ground_truth']} without ground truth"
            if stats["samples_without_ground_truth"] else "")),
        ("Has", ", ".join(k for k, v in caps.items() if v) or "nothing"),
        ("Lacks", ", ".join(k for k, v in caps.items() if not v) or "nothing"),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {v}" for k, v in rows]
    name_w = max([len("split")] + [len(n) for n in stats["splits"]]) + 2
    lines += ["", f"{'split':<{name_w}}" + "".join(f"{side + ' scenes/samples':>22}" for side in IMPORTED_SIDE_COLUMNS)
              + "  rule"]
    for name, e in stats["splits"].items():
        cells = [f"{e[side]['scenes']}/{e[side]['samples']}" if side in e else MISSING for side in IMPORTED_SIDE_COLUMNS]
        lines.append(f"{name:<{name_w}}" + "".join(f"{c:>22}" for c in cells) + f"  {e['rule']}")
    return "\n".join(lines)


def format_table(stats: dict) -> str:
    """A plain-text Table I (the paper's parameters) followed by split and scene counts; for an
    imported dataset its source, grasps, capabilities and splits."""
    if "extension" in stats:
        return _format_imported(stats)
    lib, held = stats["library"], stats["heldout"]
    gpi = lib["grasps_per_instance"]
    grasps = f"{gpi['min']} per instance" if gpi["min"] == gpi["max"] else \
        f"{gpi['min']}-{gpi['max']} per instance (mean {gpi['mean']:.1f})"
    rows = [
        ("Num of categories", f"{lib['categories']} ({stats['categories_in_scenes']} in scenes)"),
        ("Num of instances", f"{lib['instances']} ({stats['instances_in_scenes']} in scenes)"),
        ("Num of tasks", f"{lib['tasks']} ({stats['tasks_with_samples']} with samples)"),
        ("Num of templates", f"{lib['templates']} ({lib['heldout_templates']} held out)"),
        ("Grasp type", "planar"),
        ("Num of grasps", grasps),
        ("Data split type", "scene, instance, category, category-task"),
        ("Held out", f"{held['instances']} instances, {held['categories']} categories, "
                     f"{held['category_task_pairs']} of {lib['category_pairs']} category-task pairs"),
        ("Scenes", f"{stats['scenes']} at {stats['image_size']} px, seed {stats['seed']}"),
        ("Objects per scene", f"{stats['objects_per_scene']['min']}-{stats['objects_per_scene']['max']} "
                              f"(mean {stats['objects_per_scene']['mean']:.2f})"),
        ("Clutter", ", ".join(f"{k} {v}" for k, v in stats["clutter"].items())),
        ("Samples", str(stats["samples"])),
        ("Made with", ", ".join(f"{k} {v}" for k, v in stats["software"].items()) or "(not recorded)"),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {v}" for k, v in rows]
    lines += ["", f"{'split':<14}{'train scenes':>13}{'train samples':>15}{'test scenes':>13}"
                  f"{'test samples':>14}{'test %':>8}"]
    for split, e in stats["splits"].items():
        lines.append(f"{split:<14}{e['train']['scenes']:>13}{e['train']['samples']:>15}{e['test']['scenes']:>13}"
                     f"{e['test']['samples']:>14}{100 * e['test_share']:>7.1f}%")
    return "\n".join(lines)
