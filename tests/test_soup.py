"""graspclip.models.soup: the mean of several models' weights, for configs that match only."""

from __future__ import annotations

import pytest
import torch

from graspclip.errors import GraspclipError
from graspclip.models import GraspCLIP
from graspclip.models.soup import average_models
from helpers.train import tiny_config


def saved(tmp_path, name, seed, **options):
    torch.manual_seed(seed)
    return GraspCLIP(tiny_config(encoder="random", **options)).save_pretrained(tmp_path / name)


def test_the_soup_holds_the_mean_of_every_weight(tmp_path):
    dirs = [saved(tmp_path, "a", 0), saved(tmp_path, "b", 1)]
    a, b = (GraspCLIP.from_pretrained(d).trainable_state_dict() for d in dirs)
    soup = average_models(dirs).trainable_state_dict()
    assert soup.keys() == a.keys()
    floats = [k for k in a if a[k].is_floating_point()]
    assert any(not torch.equal(a[k], b[k]) for k in floats)  # the two models differ, so the test can fail
    for k in floats:
        torch.testing.assert_close(soup[k], (a[k] + b[k]) / 2)


def test_the_soup_predicts_like_its_weights_loaded_by_hand(tmp_path):
    import numpy as np

    dirs = [saved(tmp_path, "a", 0), saved(tmp_path, "b", 1)]
    soup = average_models(dirs)
    out = soup.save_pretrained(tmp_path / "soup")
    image = np.random.default_rng(0).integers(0, 256, (64, 80, 3), dtype=np.uint8)
    [g1], [g2] = soup.predict(image, "pick up the mug"), GraspCLIP.from_pretrained(out).predict(image, "pick up the mug")
    assert (g1.x, g1.y, g1.theta) == pytest.approx((g2.x, g2.y, g2.theta))


def test_models_of_other_configs_are_refused(tmp_path):
    dirs = [saved(tmp_path, "a", 0), saved(tmp_path, "b", 1, rank_weight=0.6)]
    with pytest.raises(GraspclipError, match="another config"):
        average_models(dirs)
    with pytest.raises(GraspclipError, match="at least two"):
        average_models(dirs[:1])
