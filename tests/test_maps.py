import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from graspclip.grasp import Grasp, angle_difference
from graspclip.maps import GraspMapCodec

CODEC = GraspMapCodec()


@given(st.floats(60, 260), st.floats(60, 260), st.floats(-1.6, 1.6), st.floats(24, 140), st.floats(12, 30),
       st.sampled_from([1.0, 0.5, 0.25]))
@settings(max_examples=60, deadline=None)
def test_encode_decode_round_trip(x, y, theta, width, height, scale):
    """An isolated grasp comes back within one bin, one map pixel and 5 % of its width."""
    size = (320, 320)
    map_size = (int(320 * scale), int(320 * scale))
    g = Grasp(x, y, theta, width, height)
    maps = CODEC.encode([g], size, map_size)
    (out,) = CODEC.decode(maps["quality"], maps["angle"], maps["width"], size, top_k=1)
    assert angle_difference(out.theta, g.theta) <= CODEC.bin_size + 1e-9
    assert math.hypot(out.x - g.x, out.y - g.y) <= 1.0 / scale * math.sqrt(2) + 1e-6
    assert abs(out.width - g.width) <= 0.05 * g.width
    assert out.height == CODEC.jaw_height


def test_width_scale_shared_between_encode_and_decode():
    # The GR-ConvNet bug: trained /112, decoded x150. Here both sides read codec.max_width.
    codec = GraspMapCodec(max_width=100.0)
    g = Grasp(50, 50, 0.0, 60, 20)
    maps = codec.encode([g], (100, 100))
    assert maps["width"].max() == pytest.approx(0.6)
    (out,) = codec.decode(maps["quality"], maps["angle"], maps["width"], (100, 100))
    assert out.width == pytest.approx(60, rel=0.01)


def test_overlapping_grasps_do_not_overwrite():
    a = Grasp(50, 50, 0.0, 60, 20)
    b = Grasp(50, 50, math.pi / 2 - 0.01, 30, 20)
    maps = CODEC.encode([a, b], (100, 100))
    centre_bins = np.nonzero(maps["angle"][:, 50, 50])[0]
    assert set(centre_bins) == {CODEC.angle_to_bin(a.theta), CODEC.angle_to_bin(b.theta)}
    assert maps["width"][50, 50] == pytest.approx((60 + 30) / 2 / CODEC.max_width)


def test_top_k_peaks_are_separated_and_ranked():
    grasps = [Grasp(60, 60, 0.0, 40, 20), Grasp(200, 200, 1.0, 40, 20), Grasp(60, 220, -1.0, 40, 20)]
    maps = CODEC.encode(grasps, (320, 320), (160, 160))
    maps["quality"][100:, :] *= 0.5  # make the ranking unambiguous: the upper grasp first
    out = CODEC.decode(maps["quality"], maps["angle"], maps["width"], (320, 320), top_k=5)
    assert len(out) >= 3
    assert out[0].score >= out[1].score >= out[2].score
    assert math.hypot(out[0].x - 60, out[0].y - 60) < 3
    for i, p in enumerate(out):
        for q in out[i + 1:]:
            assert math.hypot(p.x - q.x, p.y - q.y) >= CODEC.peak_min_distance - 1e-6


def test_tiny_and_offimage_grasps():
    maps = CODEC.encode([Grasp(10, 10, 0, 1, 1)], (80, 80), (20, 20))
    assert maps["quality"].sum() >= 1  # the centre pixel is always marked
    maps = CODEC.encode([Grasp(-50, -50, 0, 10, 10)], (80, 80), (20, 20))
    assert maps["quality"].sum() == 0


def test_shape_errors():
    with pytest.raises(ValueError, match="uniform"):
        CODEC.encode([], (100, 100), (50, 25))
    q = np.zeros((10, 10))
    with pytest.raises(ValueError, match="shapes"):
        CODEC.decode(q, np.zeros((12, 10, 10)), q, (10, 10))
    with pytest.raises(ValueError):
        CODEC.decode(q, np.zeros((120, 10, 10)), q, (10, 10), top_k=0)


def test_codec_dict_round_trip():
    c = GraspMapCodec(max_width=90.0)
    assert GraspMapCodec.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="unknown"):
        GraspMapCodec.from_dict({"bogus": 1})


def test_decode_noisy_and_empty_maps():
    rng = np.random.default_rng(0)
    q = rng.random((80, 80))
    out = CODEC.decode(q, rng.random((120, 80, 80)), rng.random((80, 80)), (320, 320), top_k=10)
    assert len(out) == 10 and all(0 <= g.x < 320 and 0 <= g.y < 320 for g in out)
    assert [g.score for g in out] == sorted((g.score for g in out), reverse=True)
    zeros = np.zeros((80, 80))
    assert CODEC.decode(zeros, np.zeros((120, 80, 80)), zeros, (320, 320), top_k=3) == []


def test_jaw_height_is_the_labels_jaw():
    # One quantity, one value: the predicted jaw size is the gripper's, as the dataset's labels draw it
    # (its pads seen from the camera at table level; grasps above the table look up to ~20 % larger).
    from graspclip.maps import DEFAULT_JAW_HEIGHT_PX
    from graspclip.scenes.config import SceneConfig

    cfg = SceneConfig()
    at_table = cfg.jaw_size_m * cfg.image_size / cfg.workspace_m
    assert at_table <= DEFAULT_JAW_HEIGHT_PX <= 1.1 * at_table


@pytest.mark.parametrize("n", [0, 1, 7, 30])
def test_sparse_angle_targets_hold_the_dense_ones(n):
    rng = np.random.default_rng(n)
    grasps = [Grasp(*rng.uniform([-10, -10, -1.6, 0.5, 0.5], [110, 110, 1.6, 50, 15])) for _ in range(n)]
    dense = CODEC.encode(grasps, (100, 100), (50, 50))
    sparse = CODEC.encode(grasps, (100, 100), (50, 50), sparse_angle=True)
    rebuilt = np.zeros_like(dense["angle"])
    pix, bins = sparse["angle_index"].T
    rebuilt[bins, pix // 50, pix % 50] = 1.0
    assert np.array_equal(rebuilt, dense["angle"])
    assert np.array_equal(sparse["quality"], dense["quality"]) and np.array_equal(sparse["width"], dense["width"])


def test_angle_smoothing_reads_the_broad_mode_and_wraps():
    codec = GraspMapCodec(angle_sigma=4.0)
    p = np.full(codec.num_bins, 0.01)
    p[30] = 0.9  # one sharp bin
    p[80:90] = 0.6  # a broad mode
    assert GraspMapCodec(angle_sigma=0.0).peak_angle(p, logits=False) == 30
    assert 80 <= codec.peak_angle(p, logits=False) < 90
    q = np.full(codec.num_bins, 0.01)
    q[[0, 1, 2, 117, 118, 119]] = 0.6  # a mode across the +-pi/2 seam
    q[60] = 0.9
    assert codec.peak_angle(q, logits=False) in (0, 119)
    logits = np.log(p / (1 - p))
    assert codec.peak_angle(logits) == codec.peak_angle(p, logits=False)
