"""benchmarks/relabel_objects.py: generator 1.0's object samples merged by generator 1.1's rule."""

from __future__ import annotations

from helpers.scripts import load_script


def test_object_samples_of_one_category_and_task_merge_and_keep_only_shared_sides():
    rl = load_script("benchmarks/relabel_objects.py")
    annotations = [{"objects": [{"index": 0, "category": "fork"}, {"index": 1, "category": "mug"},
                                {"index": 2, "category": "fork"}]}]
    samples = [
        {"id": 0, "scene": 0, "kind": "object", "task": "eat", "objects": [0], "splits": {"scene": "train", "instance": "test"}},
        {"id": 1, "scene": 0, "kind": "object", "task": "drink", "objects": [1], "splits": {"scene": "train"}},
        {"id": 2, "scene": 0, "kind": "object", "task": "eat", "objects": [2], "splits": {"scene": "train"}},
        {"id": 3, "scene": 0, "kind": "task_only", "task": "eat", "objects": [0, 2], "splits": {"scene": "train"}},
    ]
    out = rl.merged_samples(samples, annotations)
    assert [(s["id"], s["kind"], s["task"], s["objects"], s["splits"]) for s in out] == [
        (0, "object", "eat", [0, 2], {"scene": "train"}),  # the instance side was only one fork's
        (1, "object", "drink", [1], {"scene": "train"}),
        (2, "task_only", "eat", [0, 2], {"scene": "train"})]
