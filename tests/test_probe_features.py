"""benchmarks/probe_features.py: the mask pooling and the linear probe, on small synthetic inputs."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers.scripts import load_script

from graspclip.inference import letterbox

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest.py


@pytest.fixture(scope="module")
def pf():
    return load_script("benchmarks/probe_features.py")


def test_pooling_weights_cells_by_the_share_of_the_mask_on_them(pf):
    features = torch.arange(2 * 4 * 4, dtype=torch.float32).reshape(2, 4, 4)  # (C, h, w), stride 2 on 8 px
    mask = np.zeros((1, 8, 8), np.float32)
    mask[0, 0:2, 0:3] = 1.0  # all of cell (0, 0), half of cell (0, 1)
    pooled, cells = pf.pool_objects(features, mask)
    assert cells[0] == pytest.approx(1.5)
    expected = (features[:, 0, 0] + 0.5 * features[:, 0, 1]) / 1.5
    np.testing.assert_allclose(pooled[0], expected.numpy(), rtol=1e-6)


def test_masks_follow_the_letterbox_and_leave_the_padding_empty(pf):
    instance = np.full((20, 40), -1, np.int16)
    instance[:, :20] = 0  # object 0: the left half of a wide image
    canvas, transform = letterbox(np.zeros((20, 40, 3), np.uint8), 20)  # scale 0.5, rows 5..14 hold the image
    [mask] = pf.object_masks(instance, [0], transform)
    assert mask.shape == canvas.shape[:2]
    assert mask.sum() == pytest.approx(instance.size / 2 * 0.25)
    assert not mask[:5].any() and not mask[15:].any() and not mask[:, 10:].any()


def test_a_crop_is_a_square_around_the_object_grey_past_the_edge(pf):
    image = np.arange(100 * 100, dtype=np.int32).reshape(100, 100)
    on = np.zeros((100, 100), bool)
    on[0:40, 10:30] = True  # 40 tall, 20 wide, at the top edge
    crop = pf.crop_square(image, on, 0.25, -1)
    assert crop.shape == (60, 60)  # the longer side, a quarter of it added on each side
    assert (crop[:10] == -1).all() and (crop[:, :10] == -1).all()  # beyond the top and left edges: fill
    assert crop[10, 10] == image[0, 0] and crop[59, 59] == image[49, 49]  # centred on the box (19.5, 19.5)
    tiny = np.zeros((100, 100), bool)
    tiny[50, 50] = True
    assert pf.crop_square(image, tiny, 0.25, -1).shape == (pf.CROP_MIN_PX, pf.CROP_MIN_PX)


def _rows(rng, n_scenes=60, per_scene=4, n_classes=5):
    """Synthetic probe input: level /16 holds the class (well separated clusters), /32 pure noise."""
    category = rng.integers(n_classes, size=n_scenes * per_scene)
    centres = rng.normal(size=(n_classes, 16)) * 4.0
    separable = centres[category] + rng.normal(size=(len(category), 16))
    noise = rng.normal(size=(len(category), 16))
    features = {"/4": noise.copy(), "/16": separable, "/32": noise}
    features["all"] = np.concatenate(list(features.values()), axis=1)
    return {"features": features, "cells": {lv: np.full(len(category), 2.0) for lv in ("/4", "/16", "/32")},
            "category": np.array([f"c{k}" for k in category]), "scene": np.repeat(np.arange(n_scenes), per_scene),
            "area": rng.integers(10, 1000, size=len(category)), "hidden": 0}


def test_probe_reads_the_class_from_the_level_that_holds_it(pf):
    results = {r["level"]: r for r in pf.probe(_rows(np.random.default_rng(0)))}
    assert results["/16"]["accuracy"]["rate"] > 0.95
    assert results["all"]["accuracy"]["rate"] > 0.9
    assert results["/32"]["accuracy"]["rate"] < 0.5  # chance is 0.2: no leak between levels or sides
    assert results["/16"]["accuracy"]["n"] == 4 * 18  # the 30 % of 60 scenes held out
    assert results["/16"]["accuracy_small"]["n"] == pytest.approx(results["/16"]["accuracy"]["n"] / 2, abs=2)


def test_split_keeps_every_scene_on_one_side(pf):
    scenes = np.repeat(np.arange(10), 3)
    train = pf.scene_split(scenes, 0.7, seed=1)
    assert train.sum() == 21
    for s in range(10):
        assert len(set(train[scenes == s])) == 1
    assert not np.array_equal(np.flatnonzero(train), np.arange(21))  # shuffled, not the first scenes


def test_train_data_rows_train_and_the_others_test(pf):
    rng = np.random.default_rng(3)
    first, second = _rows(rng, n_scenes=10), _rows(rng, n_scenes=5)
    rows, train = pf.merge_rows(first, second)
    assert train.sum() == 40 and (~train).sum() == 20
    assert np.array_equal(rows["features"]["/16"][~train], second["features"]["/16"])
    assert not set(rows["scene"][train]) & set(rows["scene"][~train])
    [r] = [r for r in pf.probe(rows, train=train) if r["level"] == "/16"]
    assert r["accuracy"]["n"] == 20
