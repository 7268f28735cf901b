"""benchmarks/compare_models.py: the paired scene-resampling interval."""

from __future__ import annotations

import pytest
from helpers.scripts import load_script


@pytest.fixture(scope="module")
def cm():
    return load_script("benchmarks/compare_models.py")


def rows(successes, scenes):
    return [{"scene": s, "success": ok} for ok, s in zip(successes, scenes)]


def test_identical_models_differ_by_exactly_nothing(cm):
    a = rows([True, False, True, True], [0, 0, 1, 2])
    assert cm.paired_scene_interval(a, a, lambda r: float(r["success"])) == (0.0, 0.0, 0.0)


def test_a_gain_in_every_scene_has_an_interval_above_zero(cm):
    scenes = [s for s in range(20) for _ in range(5)]
    first = rows([i % 5 == 0 for i in range(100)], scenes)  # 1 of 5 per scene
    other = rows([i % 5 < 3 for i in range(100)], scenes)  # 3 of 5 per scene
    point, low, high = cm.paired_scene_interval(first, other, lambda r: float(r["success"]))
    assert point == pytest.approx(0.4) and low == pytest.approx(0.4) and high == pytest.approx(0.4)


def test_a_gain_in_one_scene_only_is_not_shown(cm):
    scenes = [s for s in range(10) for _ in range(10)]
    first = rows([False] * 100, scenes)
    other = rows([i < 10 for i in range(100)], scenes)  # scene 0 all right, the rest unchanged
    point, low, high = cm.paired_scene_interval(first, other, lambda r: float(r["success"]))
    assert point == pytest.approx(0.1) and low == 0.0 < point < high
