import math

import pytest

from graspclip.grasp import Grasp
from graspclip.metrics import grasp_success, success_rate, top_k_success

GT = Grasp(100, 100, math.radians(10), 40, 20)


def test_success_requires_both_angle_and_iou():
    assert grasp_success(Grasp(102, 101, math.radians(25), 40, 20), [GT])
    assert not grasp_success(Grasp(102, 101, math.radians(45), 40, 20), [GT])  # 35 deg off
    assert not grasp_success(Grasp(160, 100, math.radians(10), 40, 20), [GT])  # no overlap


def test_angle_tolerance_is_strict_and_modulo_pi():
    gt = Grasp(100, 100, math.radians(89), 40, 20)
    assert grasp_success(Grasp(100, 100, math.radians(-89), 40, 20), [gt])
    assert not grasp_success(Grasp(100, 100, math.radians(-25), 40, 20), [Grasp(100, 100, math.radians(20), 40, 20)])
    exactly_30 = Grasp(100, 100, math.radians(40), 40, 20)
    assert not grasp_success(exactly_30, [GT])  # "under 30 degrees"


def test_iou_threshold_boundary():
    # Shifting a copy along its closing axis by d gives IoU = (40 - d) / (40 + d): 0.25 at d = 24.
    def shifted(d):
        return Grasp(100 + d * math.cos(GT.theta), 100 - d * math.sin(GT.theta), GT.theta, 40, 20)

    assert GT.iou(shifted(24)) == pytest.approx(0.25, abs=1e-9)
    assert grasp_success(shifted(23.9), [GT])
    assert not grasp_success(shifted(24.1), [GT])


def test_any_ground_truth_counts_and_pixel_variant():
    far = Grasp(10, 10, 0, 20, 10)
    pred = Grasp(101, 99, math.radians(12), 42, 20)
    assert grasp_success(pred, [far, GT])
    assert grasp_success(pred, [far, GT], pixel_shape=(200, 200))
    assert not grasp_success(pred, [])


def test_top_k():
    bad = Grasp(10, 10, 0, 20, 10)
    good = Grasp(100, 100, math.radians(10), 40, 20)
    assert not top_k_success([bad, good], [GT], k=1)
    assert top_k_success([bad, good], [GT], k=2)
    with pytest.raises(ValueError):
        top_k_success([good], [GT], k=0)


def test_success_rate_wilson_interval():
    r = success_rate([True] * 8 + [False] * 2)
    assert r.rate == pytest.approx(0.8)
    assert r.ci_low < 0.8 < r.ci_high
    assert r.ci_low == pytest.approx(0.4902, abs=1e-3) and r.ci_high == pytest.approx(0.9433, abs=1e-3)
    all_ok = success_rate([True] * 20)
    assert all_ok.rate == 1.0 and all_ok.ci_high == 1.0 and all_ok.ci_low < 1.0
    assert math.isnan(success_rate([]).rate)
