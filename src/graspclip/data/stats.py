"""Dataset statistics: the paper's Table I, plus what the splits and scenes look like.

:func:`summarize` runs once at the end of generation and its result is stored in the manifest
(``counts``); :func:`dataset_stats` re-reads a dataset and :func:`format_table` prints it.
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path
from typing import Iterable

from . import format as fmt
from .splits import SIDES, SPLITS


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
    """Table I of a dataset on disk: its library summary, partition sizes and the counts."""
    manifest = fmt.read_manifest(root)
    annotations = list(fmt.read_jsonl(Path(root) / fmt.ANNOTATIONS, manifest["files"][fmt.ANNOTATIONS]))
    samples = list(fmt.read_jsonl(Path(root) / fmt.SAMPLES, manifest["files"][fmt.SAMPLES]))
    part = manifest["partition"]
    return {
        "root": str(root),
        "format_version": manifest["format_version"],
        "generator_version": manifest["generator_version"],
        "seed": manifest["seed"],
        "image_size": manifest["config"]["image_size"],
        "library": manifest["library"],
        "heldout": {"instances": len(part["heldout_instances"]), "categories": len(part["heldout_categories"]),
                    "category_task_pairs": len(part["heldout_pairs"])},
        **summarize(manifest, annotations, samples),
    }


def format_table(stats: dict) -> str:
    """A plain-text Table I (the paper's parameters) followed by split and scene counts."""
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
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {v}" for k, v in rows]
    lines += ["", f"{'split':<14}{'train scenes':>13}{'train samples':>15}{'test scenes':>13}"
                  f"{'test samples':>14}{'test %':>8}"]
    for split, e in stats["splits"].items():
        lines.append(f"{split:<14}{e['train']['scenes']:>13}{e['train']['samples']:>15}{e['test']['scenes']:>13}"
                     f"{e['test']['samples']:>14}{100 * e['test_share']:>7.1f}%")
    return "\n".join(lines)
