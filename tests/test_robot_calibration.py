"""Calibration files: the worked examples load, every error path says what is wrong."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from graspclip.errors import GraspclipError
from graspclip.robot.calibration import (Calibration, CalibrationError, calibration_from_dict, load_calibration,
                                         save_calibration)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "calibration"


@pytest.fixture()
def good() -> dict:
    return yaml.safe_load((EXAMPLES / "topdown.yaml").read_text())


def _with(d: dict, path: str, value=None, delete: bool = False) -> dict:
    d = copy.deepcopy(d)
    *parents, last = path.split(".")
    node = d
    for p in parents:
        node = node[p]
    if delete:
        del node[last]
    else:
        node[last] = value
    return d


@pytest.mark.parametrize("name", ["topdown", "tilted"])
def test_worked_examples_load(name):
    calib = load_calibration(EXAMPLES / f"{name}.yaml")
    assert (calib.width, calib.height) == (640, 480)
    assert np.allclose(calib.rotation.T @ calib.rotation, np.eye(3), atol=1e-6)
    # Both cameras look down at the table: the optical axis has a negative robot z.
    assert calib.rotation[2, 2] < -0.8


def test_save_load_round_trip(tmp_path, good):
    calib = calibration_from_dict(good)
    save_calibration(calib, tmp_path / "c.yaml")
    again = load_calibration(tmp_path / "c.yaml")
    assert again.to_dict() == calib.to_dict()


@pytest.mark.parametrize("key", ["camera", "camera.intrinsics.fx", "camera.intrinsics.cy", "camera.image_size",
                                 "camera.extrinsics", "depth.units", "depth.scale", "gripper.stroke_m",
                                 "gripper.jaw_size_m"])
def test_missing_keys_are_named(good, key):
    with pytest.raises(CalibrationError, match=f"missing key '{key}"):
        calibration_from_dict(_with(good, key, delete=True), "cal.yaml")


def test_optional_keys_have_defaults(good):
    calib = calibration_from_dict(_with(_with(good, "gripper.finger_thickness_m", delete=True), "workspace", delete=True))
    assert calib.finger_thickness_m == pytest.approx(0.012) and calib.table_z_m is None


@pytest.mark.parametrize("path, value, message", [
    ("camera.intrinsics.fx", -615.0, "fx must be a positive"),
    ("camera.intrinsics.fy", "615", "fy must be a number"),
    ("camera.image_size", [640], r"image_size must be \[width, height\]"),
    ("camera.extrinsics", [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "4 x 4"),
    ("camera.extrinsics", [[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]], "not a rotation"),
    ("camera.extrinsics", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]], "not a rotation"),  # mirrored
    ("camera.extrinsics", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]], "last row"),
    ("camera.extrinsics", [[1, 0, 0, 500], [0, 1, 0, 0], [0, 0, 1, 750], [0, 0, 0, 1]], "in metres"),
    ("depth.units", "cm", "depth.units must be one of m, mm"),
    ("depth.scale", 0, "depth.scale must be a positive"),
    ("gripper.stroke_m", 85, "gripper.stroke_m must be in metres"),
    ("camera.lens", "wide", "unknown key"),
])
def test_invalid_values_are_explained(good, path, value, message):
    with pytest.raises(CalibrationError, match=message):
        calibration_from_dict(_with(good, path, value), "cal.yaml")


def test_file_errors(tmp_path):
    with pytest.raises(CalibrationError, match="does not exist"):
        load_calibration(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("camera: [unclosed\n")
    with pytest.raises(CalibrationError, match="not valid YAML"):
        load_calibration(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(CalibrationError, match="must be a mapping"):
        load_calibration(bad)
    assert issubclass(CalibrationError, GraspclipError)


def _table_depth(calib: Calibration, units_per_m: float) -> np.ndarray:
    return np.full((calib.height, calib.width), 0.75 * units_per_m, np.float32)


def test_depth_units_convert(good):
    mm = calibration_from_dict(good)  # units: mm, scale 1
    depth = mm.depth_to_metres(_table_depth(mm, 1000.0).astype(np.uint16))
    assert depth.dtype == np.float32 and np.allclose(depth, 0.75)
    scaled = calibration_from_dict(_with(_with(good, "depth.units", "m"), "depth.scale", 0.001))  # RealSense style
    assert np.allclose(scaled.depth_to_metres(_table_depth(mm, 1000.0)), 0.75)


def test_millimetres_declared_as_metres_is_detected(good):
    calib = calibration_from_dict(_with(good, "depth.units", "m"))
    with pytest.raises(CalibrationError, match="look like millimetres: set depth.units: mm"):
        calib.depth_to_metres(_table_depth(calib, 1000.0))


def test_metres_declared_as_millimetres_is_detected(good):
    calib = calibration_from_dict(good)
    with pytest.raises(CalibrationError, match="look like metres: set depth.units: m"):
        calib.depth_to_metres(_table_depth(calib, 1.0))


def test_depth_holes_and_shape(good):
    calib = calibration_from_dict(good)
    depth = _table_depth(calib, 1000.0)
    depth[:10] = 0
    depth[10:20] = np.nan
    out = calib.depth_to_metres(depth)
    assert np.isnan(out[:20]).all() and np.allclose(out[20:], 0.75)
    with pytest.raises(CalibrationError, match="no valid pixels"):
        calib.depth_to_metres(np.zeros((480, 640)))
    with pytest.raises(CalibrationError, match="calibration is for 640 x 480"):
        calib.depth_to_metres(np.ones((240, 320)) * 750)
