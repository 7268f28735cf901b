"""Split partitions and scene plans: determinism and the leakage rules, on synthetic tables.

The generated-dataset tests (test_data_generate.py) check the same rules end to end on rendered
scenes; these run the planner over many scenes in milliseconds.
"""

from __future__ import annotations

import numpy as np
import pytest

from graspclip.data.splits import (SPLITS, TEST_FRACTION, Partition, SceneObjects, assign_samples,
                                   count_sides, make_partition, object_sample_targets, plan_scenes,
                                   scene_samples)

N_CATEGORIES = 28
TASK_NAMES = [f"t{k:02d}" for k in range(37)] + ["handover"]


def synthetic_tables(seed: int = 0) -> tuple[dict[str, str], dict[str, tuple[str, ...]]]:
    """28 categories with 1-5 instances (96 in all) and 2-5 tasks each, handover for all."""
    rng = np.random.default_rng(seed)
    counts = np.full(N_CATEGORIES, 3)
    counts[:12] += 1  # 12 * 4 + 16 * 3 = 96
    counts[0], counts[1] = 1, 7  # a single-instance category must never lose its instance
    instances = {f"c{c:02d}_{k}": f"c{c:02d}" for c in range(N_CATEGORIES) for k in range(counts[c])}
    tasks_for = {}
    for c in range(N_CATEGORIES):
        own = rng.choice(TASK_NAMES[:-1], size=int(rng.integers(1, 5)), replace=False)
        tasks_for[f"c{c:02d}"] = tuple(sorted(own)) + ("handover",)
    return instances, tasks_for


def test_partition_is_a_function_of_the_seed():
    instances, tasks_for = synthetic_tables()
    a, b = make_partition(7, instances, tasks_for), make_partition(7, instances, tasks_for)
    assert a == b
    assert a != make_partition(8, instances, tasks_for)
    assert Partition.from_dict(a.to_dict()) == a


@pytest.mark.parametrize("seed", range(5))
def test_partition_constraints(seed):
    instances, tasks_for = synthetic_tables(seed)
    p = make_partition(seed, instances, tasks_for)
    cats = set(tasks_for)
    h_cat = set(p.heldout_categories)
    assert len(h_cat) == round(TEST_FRACTION * N_CATEGORIES)
    seen = cats - h_cat
    # Every task of a held-out category is still afforded by a seen category.
    for c in h_cat:
        for t in tasks_for[c]:
            assert any(t in tasks_for[s] for s in seen), (c, t)
    # Held-out instances: of seen categories, one of every category with >= 2, none the last one.
    h_inst = set(p.heldout_instances)
    for c in seen:
        members = [i for i, ic in instances.items() if ic == c]
        held = [i for i in members if i in h_inst]
        assert len(held) < len(members), c
        if len(members) >= 2:
            assert held, c
    assert all(instances[i] in seen for i in h_inst)
    n_seen_instances = sum(instances[i] in seen for i in instances)
    assert len(h_inst) >= round(TEST_FRACTION * n_seen_instances)
    # Held-out pairs: afforded, of seen categories, each category and task kept with another partner.
    pairs = [(c, t) for c in seen for t in tasks_for[c]]
    h_pair = set(p.heldout_pairs)
    assert 0 < len(h_pair) <= round(TEST_FRACTION * len(pairs))
    for c, t in h_pair:
        assert c in seen and t in tasks_for[c]
        assert any(c2 == c and (c2, t2) not in h_pair for c2, t2 in pairs if t2 != t)
        assert any(t2 == t and (c2, t2) not in h_pair for c2, t2 in pairs if c2 != c)


def _expected_scenes(plans, instances, tasks_for):
    for plan in plans:
        cats = tuple(instances[i] for i in plan.instance_ids)
        valid = frozenset((o, t) for o, c in enumerate(cats) for t in tasks_for[c])
        yield SceneObjects(plan.index, frozenset(plan.test_of), plan.instance_ids, cats, valid)


def test_plans_are_deterministic_prefix_stable_and_varied():
    instances, tasks_for = synthetic_tables()
    p = make_partition(3, instances, tasks_for)
    a = plan_scenes(3, 200, p, instances, tasks_for, clutter_mix=0.5)
    assert a == plan_scenes(3, 200, p, instances, tasks_for, clutter_mix=0.5)
    assert a[:50] == plan_scenes(3, 50, p, instances, tasks_for, clutter_mix=0.5)
    assert {s for pl in a for s in pl.test_of} == set(SPLITS)
    sizes = [len(pl.instance_ids) for pl in a]
    assert min(sizes) == 1 and max(sizes) == 6
    assert all(len(set(pl.instance_ids)) == len(pl.instance_ids) for pl in a)
    heavy = [pl for pl in a if pl.clutter == "heavy"]
    assert 0.3 < len(heavy) / len(a) < 0.7 and all(len(pl.instance_ids) >= 2 for pl in heavy)
    assert len({pl.seed for pl in a}) == len(a)


def test_leakage_rules_and_balance_over_many_scenes():
    instances, tasks_for = synthetic_tables(1)
    p = make_partition(1, instances, tasks_for)
    plans = plan_scenes(1, 400, p, instances, tasks_for)
    scenes = {s.index: s for s in _expected_scenes(plans, instances, tasks_for)}
    samples = assign_samples(scenes.values(), p)
    h_inst, h_cat, h_pair = set(p.heldout_instances), set(p.heldout_categories), set(p.heldout_pairs)

    def side_scenes(split, side):
        return {s["scene"] for s in samples if s["splits"].get(split) == side}

    # scene: disjoint scenes, test instances seen in training.
    tr, te = side_scenes("scene", "train"), side_scenes("scene", "test")
    assert tr and te and not tr & te
    seen = {i for k in tr for i in scenes[k].instance_ids}
    assert all(i in seen for k in te for i in scenes[k].instance_ids)
    # instance: no train scene holds a held-out instance; test targets them.
    assert not any(i in h_inst for k in side_scenes("instance", "train") for i in scenes[k].instance_ids)
    # category: task-only everywhere; no held-out category in train scenes.
    assert all(s["kind"] == "task_only" for s in samples if "category" in s["splits"])
    assert not any(c in h_cat for k in side_scenes("category", "train") for c in scenes[k].categories)
    for s in samples:
        sc = scenes[s["scene"]]
        if s["splits"].get("instance") == "test":
            assert any(sc.instance_ids[o] in h_inst for o in s["objects"])
        if s["splits"].get("category") == "test":
            assert any(sc.categories[o] in h_cat and s["task"] in tasks_for[sc.categories[o]]
                       for o in range(len(sc.categories)))
        pairs = {(sc.categories[o], s["task"]) for o in s["objects"]}
        if s["splits"].get("category_task") == "train":
            assert not pairs & h_pair
        if s["splits"].get("category_task") == "test":
            assert pairs <= h_pair
    # Every split is near 80 / 20 in samples.
    for split, c in count_sides(samples).items():
        share = c["test"] / (c["train"] + c["test"])
        assert abs(share - TEST_FRACTION) < 0.03, (split, c)


def test_an_object_sample_targets_every_object_of_the_named_category():
    # "use the fork to eat" with two forks on the table: either fork serves, so both are targets;
    # a fork without grasps for a task is not a target of that task.
    cats = ("fork", "mug", "fork")
    valid = frozenset({(0, "eat"), (2, "eat"), (2, "handover"), (1, "drink"), (1, "handover")})
    assert object_sample_targets(dict(enumerate(cats)), valid) == [
        ("eat", [0, 2]), ("handover", [2]), ("drink", [1]), ("handover", [1])]
    scene = SceneObjects(0, frozenset(), ("fork_00", "mug_00", "fork_01"), cats, valid)
    samples = scene_samples(scene, Partition((), (), ()))
    objects = {(s["kind"], s["task"]): s["objects"] for s in samples if s["kind"] == "object" and s["task"] == "eat"}
    assert objects == {("object", "eat"): [0, 2]}
    assert len([s for s in samples if s["kind"] == "object"]) == 4  # one per (category, task), not per object
    assert {s["task"]: s["objects"] for s in samples if s["kind"] == "task_only"}["handover"] == [1, 2]
    # unique categories: one sample per (object, task), as before
    single = object_sample_targets({0: "fork", 1: "mug"}, {(0, "eat"), (1, "drink")})
    assert single == [("eat", [0]), ("drink", [1])]
