"""graspclip.client against a real server: paths, bytes and arrays in, grasps and poses out, and
errors as GraspServiceError; and the client needs neither torch nor numpy."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

pytest.importorskip("fastapi")

from graspclip.client import GraspClient, GraspServiceError, png_from_array  # noqa: E402
from graspclip.serve.app import create_app  # noqa: E402
from test_serve_api import CALIBRATION, TABLE_MM  # noqa: E402
from helpers.serve import EXAMPLES, example, example_array, serving, tiny_models  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest.py

CLIENT_FILE = Path(__file__).resolve().parent.parent / "src" / "graspclip" / "client.py"
ROBOT_EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "robot_client.py"


@pytest.fixture(scope="module")
def url():
    with serving(create_app(tiny_models())) as base:
        yield base


def test_png_from_array_round_trips_rgb_grey_and_16_bit():
    import io

    rng = np.random.default_rng(0)
    for a in (rng.integers(0, 256, (7, 5, 3), dtype=np.uint8), rng.integers(0, 256, (4, 9), dtype=np.uint8),
              rng.integers(0, 65536, (6, 3), dtype=np.uint16)):
        back = np.asarray(Image.open(io.BytesIO(png_from_array(a))))
        assert back.shape == a.shape and (back.astype(np.int64) == a).all()
    with pytest.raises(ValueError):
        png_from_array(np.zeros((3, 3), np.float32))


def test_path_bytes_and_array_give_the_same_grasps(url):
    client = GraspClient(url)
    by_path = client.predict(EXAMPLES / "kitchen.png", "pick up the mug", top_k=2)
    assert by_path == client.predict(example(), "pick up the mug", top_k=2)
    assert by_path == client.predict(example_array()[:, :, :3], "pick up the mug", top_k=2)
    assert len(by_path) == 2 and set(by_path[0]) == {"x", "y", "theta", "width", "height", "score"}


def test_health(url):
    doc = GraspClient(url).health()
    assert doc["model_loaded"] and doc["encoder"] == "random"


def test_poses_from_a_yaml_file_and_an_array_depth(url, tmp_path):
    calib = tmp_path / "calibration.yaml"
    calib.write_text(yaml.safe_dump(CALIBRATION))
    depth = np.full((320, 320), TABLE_MM, np.uint16)
    grasps = GraspClient(url).predict(example(), "hand me the mug", top_k=2, depth=depth, calibration=calib)
    assert all(g["pose"]["position"][2] == pytest.approx(0.0, abs=1e-6) for g in grasps)
    same = GraspClient(url).predict(example(), "hand me the mug", top_k=2, depth=depth / 1000.0,
                                    calibration={**CALIBRATION, "depth": {"units": "m", "scale": 1.0}})
    for a, b in zip(same, grasps):  # float32 metres: the same poses to well under a micrometre
        assert a["pose"]["position"] == pytest.approx(b["pose"]["position"], abs=1e-6)


def test_refusals_raise_with_the_services_code(url):
    client = GraspClient(url)
    with pytest.raises(GraspServiceError) as exc:
        client.predict(example(), "   ")
    assert (exc.value.status, exc.value.code) == (422, "invalid_instruction")
    with pytest.raises(GraspServiceError) as exc:
        client.predict(b"GIF89a....", "pick up the mug")
    assert exc.value.status == 415


def test_the_client_file_needs_neither_torch_nor_numpy():
    code = ("import importlib.util, sys; spec = importlib.util.spec_from_file_location('client', sys.argv[1]); "
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m); m.GraspClient('http://x'); "
            "print(sorted(k for k in ('torch', 'numpy', 'graspclip') if k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code, str(CLIENT_FILE)], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.replace("'", '"')) == []


def test_the_robot_example_runs_against_the_service(url, tmp_path, capsys):
    import importlib.util

    calib = tmp_path / "calibration.yaml"
    calib.write_text(yaml.safe_dump(CALIBRATION))
    depth = tmp_path / "depth.png"
    Image.fromarray(np.full((320, 320), TABLE_MM, np.uint16)).save(depth)
    spec = importlib.util.spec_from_file_location("robot_client", ROBOT_EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    code = module.main(["--url", url, "--image", str(EXAMPLES / "kitchen.png"), "--depth", str(depth),
                        "--calibration", str(calib), "--instruction", "pick up the mug"])
    out = capsys.readouterr().out
    assert code == 0 and "best grasp in the robot frame" in out and "descend to" in out
