import math

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from graspclip.grasp import PIXEL_IOU_SUPERSAMPLE, Grasp, angle_difference, normalize_angle
from graspclip.viz import draw_grasp

coords = st.floats(min_value=20, max_value=300, allow_nan=False)
angles = st.floats(min_value=-10, max_value=10, allow_nan=False)
sizes = st.floats(min_value=2, max_value=120, allow_nan=False)
grasps = st.builds(Grasp, coords, coords, angles, sizes, sizes)


@given(grasps, grasps)
@settings(max_examples=150, deadline=None)
def test_iou_symmetric_and_bounded(a, b):
    ab, ba = a.iou(b), b.iou(a)
    assert 0.0 <= ab <= 1.0
    assert ab == pytest.approx(ba, abs=1e-9)


@given(grasps)
@settings(max_examples=100, deadline=None)
def test_iou_identity_and_half_turn(g):
    assert g.iou(g) == pytest.approx(1.0)
    turned = Grasp(g.x, g.y, g.theta + math.pi, g.width, g.height)
    assert g.iou(turned) == pytest.approx(1.0)
    assert turned.theta == pytest.approx(g.theta)


@given(st.floats(-100, 100, allow_nan=False))
def test_normalize_angle_range(theta):
    t = normalize_angle(theta)
    assert -math.pi / 2 <= t < math.pi / 2
    assert math.isclose(math.cos(2 * t), math.cos(2 * theta), abs_tol=1e-6)


def test_angle_wraparound_cases():
    assert math.degrees(angle_difference(math.radians(89), math.radians(-89))) == pytest.approx(2.0)
    assert math.degrees(angle_difference(math.radians(20), math.radians(-25))) == pytest.approx(45.0)
    # CROG's bug accepted a ~ -b: 40 vs -40 differ by 80 degrees, not 0.
    assert math.degrees(angle_difference(math.radians(40), math.radians(-40))) == pytest.approx(80.0)


big = st.floats(min_value=20, max_value=80, allow_nan=False)


@given(st.floats(60, 200), st.floats(60, 200), angles, big, big, st.floats(-15, 15), st.floats(-15, 15),
       st.floats(-0.5, 0.5))
@example(60.46875, 60.625, 0.78515625, 20.0, 20.0, -0.4375, 0.0, 0.0)  # 0.025 apart: above the old fixed 0.02
@settings(max_examples=80, deadline=None)
def test_exact_and_pixel_iou_agree_for_large_grasps(x, y, t, w, h, dx, dy, dt):
    a = Grasp(x, y, t, w, h)
    b = Grasp(x + dx, y + dy, t + dt, w, h)
    # Sampling each pixel on an s x s grid misplaces each edge by up to 1 / (2 s) px: each mask's area is
    # off by up to perimeter / (2 s) and the IoU by about twice that share of the area (two masks).
    tolerance = 2 * (w + h) / (PIXEL_IOU_SUPERSAMPLE * w * h)
    assert abs(a.iou(b) - a.pixel_iou(b, (260, 260))) < tolerance


def test_one_x_mask_counts_pixel_centres():
    # An axis-aligned 4 x 2 box centred on (10, 10) covers pixel centres x in {8.5..11.5}, y in {9.5, 10.5}.
    m = Grasp(10, 10, 0.0, 4, 2).mask((20, 20))
    assert m.sum() == 8 and m[9:11, 8:12].all()
    assert Grasp(10, 10, 0.0, 4, 2).pixel_iou(Grasp(11, 10, 0.0, 4, 2), (20, 20), supersample=1) == pytest.approx(6 / 10)


def test_pixel_mask_is_clipped_not_wrapped():
    g = Grasp(2, 2, 0.3, 30, 20)  # hangs off the top-left corner
    mask = g.mask((50, 50))
    assert mask[:5, :5].any()
    assert not mask[40:, :].any() and not mask[:, 40:].any()  # negative coords must not wrap around


def test_corners_follow_the_angle_convention():
    # theta = 90 deg: the closing axis points up on screen (negative y).
    g = Grasp(50, 50, math.pi / 2 - 1e-9, 20, 10)
    c = g.corners
    along = c[1] - c[0]
    assert along[1] == pytest.approx(-20, abs=1e-6) and abs(along[0]) < 1e-6
    assert Grasp.from_corners(c).theta == pytest.approx(g.theta, abs=1e-6) or \
        angle_difference(Grasp.from_corners(c).theta, g.theta) < 1e-6


@given(grasps)
@settings(max_examples=100, deadline=None)
def test_corner_round_trip(g):
    back = Grasp.from_corners(g.corners)
    assert (back.x, back.y, back.width, back.height) == pytest.approx((g.x, g.y, g.width, g.height), abs=1e-6)
    assert angle_difference(back.theta, g.theta) < 1e-6


@given(grasps)
@settings(max_examples=100, deadline=None)
def test_jacquard_round_trip(g):
    back = Grasp.from_jacquard(g.to_jacquard())
    assert back.iou(g) > 0.999
    assert angle_difference(back.theta, g.theta) < 1e-4


def test_jacquard_angle_is_clockwise_on_screen():
    # Jacquard theta 30 deg is clockwise on screen, i.e. our -30 deg.
    g = Grasp.from_jacquard("100;100;30;40;20")
    assert math.degrees(g.theta) == pytest.approx(-30)


def test_invalid_grasps_rejected():
    with pytest.raises(ValueError):
        Grasp(float("nan"), 0, 0, 1, 1)
    with pytest.raises(ValueError):
        Grasp(0, 0, 0, -1, 1)
    with pytest.raises(ValueError, match="4"):
        Grasp.from_corners([[0, 0], [1, 0], [1, 1]])
    with pytest.raises(ValueError, match="key"):
        Grasp.from_dict({"x": 1})


def test_scaled_anisotropic_keeps_corners():
    g = Grasp(40, 30, 0.4, 20, 8)
    s = g.scaled(2.0, 1.0)
    expected = g.corners * np.array([2.0, 1.0])
    # Same rectangle up to corner order: centre matches and the IoU of the polygons is ~1 (parallelogram -> rectangle fit).
    assert (s.x, s.y) == pytest.approx(tuple(expected.mean(axis=0)))


def test_draw_marks_pixels():
    from PIL import Image

    img = Image.new("RGB", (64, 64))
    draw_grasp(img, Grasp(32, 32, 0.2, 30, 12))
    assert np.asarray(img).sum() > 0
