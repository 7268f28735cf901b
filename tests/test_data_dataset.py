"""The torch Dataset, instructions and augmentations, on the shared 64-px reference dataset."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from graspclip.data.augment import Augment, AugmentDraw
from graspclip.data.dataset import GraspDataset, collate_grasp_batch
from graspclip.data.reader import DatasetReader, iter_samples
from graspclip.errors import GraspclipError
from graspclip.grasp import Grasp
from graspclip.ontology import load_ontology
from test_data_helpers import REF_SIZE, reference_dataset


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    return reference_dataset(tmp_path_factory)


def test_item_contents_and_resizing(ref):
    native = GraspDataset(ref, "scene", "test")
    big = GraspDataset(ref, "scene", "test", image_size=96, map_size=48, with_masks=True, with_depth=True)
    assert len(native) == len(big) > 0
    a, b = native[0], big[0]
    assert a["image"].shape == (3, REF_SIZE, REF_SIZE) and a["image"].dtype == torch.float32
    assert 0.0 <= float(a["image"].min()) and float(a["image"].max()) <= 1.0
    assert b["image"].shape == (3, 96, 96)
    assert a["grasps"].shape[1] == 5 and len(a["grasps"]) > 0
    # Resizing scales positions and lengths by 96/64 and keeps angles.
    s = 96 / REF_SIZE
    assert torch.allclose(b["grasps"][:, [0, 1, 3, 4]], a["grasps"][:, [0, 1, 3, 4]] * s, atol=1e-4)
    assert torch.allclose(b["grasps"][:, 2], a["grasps"][:, 2], atol=1e-6)
    assert a["instruction"] == b["instruction"]
    maps = b["maps"]
    assert maps["quality"].shape == (1, 48, 48) and maps["angle"].shape == (120, 48, 48)
    assert maps["width"].shape == (1, 48, 48)
    for x, y, *_ in b["grasps"].tolist():  # every grasp centre is marked in the quality map
        assert maps["quality"][0, int(y * 0.5), int(x * 0.5)] == 1
    assert b["instance"].shape == (96, 96) and b["depth"].shape == (1, 96, 96)
    assert 0.3 < float(b["depth"].max()) < 2.0  # metres, from millimetre PNGs
    meta = a["meta"]
    assert {"scene_id", "target_instance", "target_category", "task", "kind", "template_id"} <= set(meta)


def test_object_sample_grasps_lie_on_the_target(ref):
    ds = GraspDataset(ref, "instance", "test", with_masks=True)
    on = total = 0
    for i in range(len(ds)):
        item = ds[i]
        if item["meta"]["kind"] != "object":
            continue
        target = item["meta"]["targets"][0]["index"]
        for x, y, *_ in item["grasps"].tolist():
            total += 1
            on += int(item["instance"][int(y), int(x)] == target)
    assert total > 0 and on / total > 0.8  # thin handles: a few centres fall on an edge pixel


def test_instructions_fixed_on_test_side_fresh_per_epoch_in_training(ref):
    ont = load_ontology()
    heldout_ids = {t.id for t in ont.templates if t.heldout}
    test = GraspDataset(ref, "scene", "test", seed=3)
    assert [test[i]["instruction"] for i in range(5)] == [test[i]["instruction"] for i in range(5)]
    train = GraspDataset(ref, "scene", "train", seed=3)
    first = [train[i]["instruction"] for i in range(20)]
    train.set_epoch(1)
    assert first != [train[i]["instruction"] for i in range(20)]
    assert all(train[i]["meta"]["template_id"] not in heldout_ids for i in range(20))
    held = GraspDataset(ref, "scene", "test", templates="heldout")
    assert all(held[i]["meta"]["template_id"] in heldout_ids for i in range(len(held)))
    for i in range(len(held)):
        kind = ont.template(held[i]["meta"]["template_id"]).kind
        assert kind == held[i]["meta"]["kind"]
    with pytest.raises(GraspclipError, match="template set"):
        GraspDataset(ref, "scene", "test", templates="fancy")
    with pytest.raises(GraspclipError, match="split"):
        GraspDataset(ref, "novel", "test")


def test_iter_samples_matches_the_dataset(ref):
    ds = GraspDataset(ref, "category_task", "test")
    samples = list(iter_samples(ref, "category_task", "test"))
    assert len(samples) == len(ds)
    for k in range(min(5, len(ds))):
        assert samples[k].instruction == ds[k]["instruction"]
        assert np.allclose([g.to_array() for g in samples[k].grasps], ds[k]["grasps"].numpy(), atol=1e-5)
        assert samples[k].image_path.is_file()


def test_collate_and_dataloader(ref):
    ds = GraspDataset(ref, "scene", "train", map_size=32, with_masks=True)
    loader = torch.utils.data.DataLoader(ds, batch_size=3, collate_fn=collate_grasp_batch)
    batch = next(iter(loader))
    assert batch["image"].shape == (3, 3, REF_SIZE, REF_SIZE)
    assert batch["maps"]["angle"].shape == (3, 120, 32, 32)
    assert len(batch["grasps"]) == len(batch["instruction"]) == len(batch["meta"]) == 3
    assert batch["instance"].shape == (3, REF_SIZE, REF_SIZE)


# ---- augmentation ------------------------------------------------------------------------
def _pixel(g: Grasp) -> tuple[int, int]:
    return int(math.floor(g.y)), int(math.floor(g.x))


@pytest.mark.parametrize("seed", range(6))
def test_augmented_grasps_land_on_the_same_object_pixels(ref, seed):
    reader = DatasetReader(ref)
    scene = seed % len(reader.annotations)
    image, inst, part = reader.rgb(scene), reader.instance_seg(scene), reader.part_seg(scene)
    grasps = [Grasp.from_array(r) for t in reader.annotations[scene]["tasks"] for r in t["grasps"]]
    if not grasps:
        pytest.skip("scene without valid grasps")
    draw = Augment(max_shift=0.05).draw(np.random.default_rng(seed))
    draw = AugmentDraw(flip=seed % 2 == 0, turns=seed % 4, shift_x=draw.shift_x, shift_y=draw.shift_y,
                       brightness=draw.brightness)
    out, moved, (inst2, part2), _ = draw.apply(image, grasps, [inst, part])
    kept = [(g, m) for g in grasps for m in [_moved(draw, g, image.shape)] if m is not None]
    assert len(moved) == len(kept)
    for (g, _), m in zip(kept, moved):
        assert inst2[_pixel(m)] == inst[_pixel(g)] and part2[_pixel(m)] == part[_pixel(g)]
    assert out.shape == (image.shape[1], image.shape[0], 3) if draw.turns % 2 else out.shape == image.shape


def _moved(draw: AugmentDraw, g: Grasp, shape) -> Grasp | None:
    """Where the grasp must go, from the corner points (independent of the code's angle formulas)."""
    h, w = shape[:2]
    pts = np.vstack([g.corners, [[g.x, g.y]]])
    if draw.flip:
        pts[:, 0] = w - pts[:, 0]
    for _ in range(draw.turns):
        pts = np.stack([pts[:, 1], w - pts[:, 0]], axis=1)
        h, w = w, h
    dx, dy = round(draw.shift_x * w), round(draw.shift_y * h)
    pts = pts + [dx, dy]
    if not (0 <= pts[4, 0] < w and 0 <= pts[4, 1] < h):
        return None
    return Grasp.from_corners(pts[:4])


@pytest.mark.parametrize("flip,turns", [(False, 1), (True, 0), (True, 3)])
def test_augmented_rectangles_match_transformed_corners(flip, turns):
    g = Grasp(20.3, 11.7, 0.4, 14.0, 5.0)
    draw = AugmentDraw(flip, turns, 0.0, 0.0)
    _, (m,), _, _ = draw.apply(np.zeros((40, 30, 3), np.uint8), [g])
    expected = _moved(draw, g, (40, 30))
    assert m.iou(expected) > 0.999


def test_colour_jitter_changes_pixels_not_grasps():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (16, 16, 3), dtype=np.uint8)
    g = Grasp(8, 8, 0.3, 6, 3)
    out, (m,), _, _ = AugmentDraw(False, 0, 0.0, 0.0, 1.2, 0.8, 1.1).apply(image, [g])
    assert m == g and not np.array_equal(out, image) and out.dtype == np.uint8


def test_augmentation_in_the_dataset_is_seeded(ref):
    ds = GraspDataset(ref, "scene", "train", augment=Augment(), with_masks=True)
    a, b = ds[0], ds[0]
    assert torch.equal(a["image"], b["image"]) and a["meta"]["augment"] == b["meta"]["augment"]
    ds.set_epoch(1)
    assert ds[0]["meta"]["augment"] != a["meta"]["augment"]


def test_target_masks_cover_the_needed_parts_of_the_targets(ref):
    # The auxiliary target map: where the instruction's targets have the parts its task needs.
    ds = GraspDataset(ref, "scene", "test", image_size=REF_SIZE, map_size=REF_SIZE // 2, with_masks=True,
                      target_mask=True, sparse_angle=True)
    ont = load_ontology()
    checked = 0
    for i in range(min(len(ds), 12)):
        item = ds[i]
        target = item["maps"]["target"][0]
        assert target.shape == (REF_SIZE // 2, REF_SIZE // 2) and 0 <= float(target.min()) <= float(target.max()) <= 1
        meta = item["meta"]
        inst, part = item["instance"].numpy(), item["part"].numpy()
        for x, y, *_ in item["grasps"].tolist():  # every ground-truth centre lies on a needed part of a target
            r, c = int(y), int(x)
            if inst[r, c] < 0:
                continue
            cat = next(t["category"] for t in meta["targets"] if t["index"] == inst[r, c])
            if ont.parts[part[r, c]] in ont.affordance(cat, meta["task"]):
                assert float(target[r // 2, c // 2]) > 0
                checked += 1
        on_target = np.isin(inst, [t["index"] for t in meta["targets"]])
        assert float(target.numpy()[~on_target[::2, ::2]].max(initial=0)) < 1  # nothing off the targets is certain
    assert checked > 0
    batch = collate_grasp_batch([ds[0], ds[1]])
    pixels = (REF_SIZE // 2) ** 2
    index = batch["maps"]["angle_index"]
    assert index.shape[1] == 2 and int(index[:, 0].max()) < 2 * pixels
    n0 = len(ds[0]["maps"]["angle_index"])
    assert torch.equal(index[n0:, 0], ds[1]["maps"]["angle_index"][:, 0] + pixels)
    flat = batch["maps"]["quality"][:, 0].flatten()
    assert bool((flat[index[:, 0]] > 0).all())  # every angle label sits on a grasp pixel


def test_category_maps_name_each_objects_category_and_nothing_off_them(ref):
    ds = GraspDataset(ref, "scene", "test", image_size=REF_SIZE, map_size=REF_SIZE // 2, with_masks=True,
                      category_mask=True)
    names = list(ds.reader.ontology.categories)
    for i in range(min(len(ds), 4)):
        item = ds[i]
        cats, inst = item["maps"]["category"].numpy(), item["instance"].numpy()[1::2, 1::2]  # PIL nearest: odd pixels
        objects = ds.reader.annotations[item["meta"]["scene"]]["objects"]
        assert cats.shape == (REF_SIZE // 2, REF_SIZE // 2) and cats.dtype == np.int64
        assert (cats[inst < 0] == -1).all()
        on = inst >= 0
        expected = np.array([names.index(objects[k]["category"]) for k in inst[on]])
        assert (cats[on] == expected).all() and on.any()


def test_object_masks_cover_the_targets_and_only_them(ref):
    ds = GraspDataset(ref, "scene", "test", image_size=REF_SIZE, map_size=REF_SIZE // 2, with_masks=True,
                      object_mask=True, target_mask=True)
    for i in range(min(len(ds), 6)):
        item = ds[i]
        obj, part = item["maps"]["object"][0].numpy(), item["maps"]["target"][0].numpy()
        on_target = np.isin(item["instance"].numpy(), [t["index"] for t in item["meta"]["targets"]])[::2, ::2]
        assert obj.shape == (REF_SIZE // 2, REF_SIZE // 2) and 0 <= obj.min() <= obj.max() <= 1
        assert obj[on_target].mean() > 0.5 and obj[~on_target].max(initial=0) < 1
        assert (obj >= part - 1e-6).all()  # a needed part is on a target object
