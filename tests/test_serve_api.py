"""POST /v1/grasps and friends over real HTTP (uvicorn on loopback): answers, and every refusal."""

from __future__ import annotations

import base64
import http.client
import io
import json
import math
import warnings

import numpy as np
import pytest
import yaml
from PIL import Image

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")

from graspclip.inference import grasps_json  # noqa: E402
from graspclip.serve import inference, poses  # noqa: E402
from graspclip.serve.app import create_app  # noqa: E402
from graspclip.serve.errors import ApiError  # noqa: E402
from graspclip.serve.limits import ServeLimits  # noqa: E402
from helpers.serve import (GIF, assert_same_grasps, example, example_array, get, png_bytes, post,  # noqa: E402
                           post_form, post_json, serving, tiny_model_copy, tiny_models)

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest.py

LIMITS = ServeLimits(max_request_bytes=1536 * 1024, max_image_side=1024, max_instruction_chars=100, max_top_k=5)
KITCHEN = ("kitchen.png", example("kitchen"))
H = W = 320
CALIBRATION = {  # a camera 0.8 m above the table looking straight down (docs/calibration.md's example)
    "camera": {"image_size": [W, H], "intrinsics": {"fx": 400.0, "fy": 400.0, "cx": 160.0, "cy": 160.0},
               "extrinsics": [[1, 0, 0, 0.5], [0, -1, 0, 0], [0, 0, -1, 0.8], [0, 0, 0, 1]]},
    "depth": {"units": "mm", "scale": 1.0},
    "gripper": {"stroke_m": 0.085, "jaw_size_m": 0.022},
}
TABLE_MM = 800


@pytest.fixture(scope="module")
def base():
    with serving(create_app(tiny_models(), LIMITS)) as url:
        yield url


@pytest.fixture(scope="module")
def reference():
    return tiny_model_copy()  # not a worker's model: no sharing with the server


def depth_png(value_mm: int = TABLE_MM, shape=(H, W)) -> bytes:
    return png_bytes(np.full(shape, value_mm, np.uint16))


def npy(array) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=True)
    return buf.getvalue()


# ---- answers ------------------------------------------------------------------------------------
def test_health_names_the_model(base):
    status, body, ctype = get(base, "/v1/health")
    doc = json.loads(body)
    assert status == 200 and ctype == "application/json"
    assert doc["model_loaded"] is True and doc["encoder"] == "random" and doc["preset"] == "cpu"
    assert doc["workers"] == 2 and doc["queue_size"] == LIMITS.queue_size and doc["version"]
    assert doc["second_look"] is False


def test_multipart_gives_the_models_own_grasps(base, reference):
    status, doc = post_form(base, {"instruction": "pick up the mug", "top_k": "3"}, {"image": KITCHEN})
    assert status == 200, doc
    expected = grasps_json(reference.predict(example_array("kitchen"), "pick up the mug", top_k=3))
    assert_same_grasps(doc["grasps"], expected["grasps"])
    assert doc["image_size"] == [W, H] and "poses" not in doc and "heatmap_png_b64" not in doc
    scores = [g["score"] for g in doc["grasps"]]
    assert len(scores) == 3 and scores == sorted(scores, reverse=True)


def test_json_body_with_a_data_url_and_the_heatmap(base, reference):
    b64 = base64.b64encode(example("sink")).decode()
    status, doc = post_json(base, {"image_b64": "data:image/png;base64," + b64, "instruction": "hand me the cup",
                                   "heatmap": True})
    assert status == 200, doc
    expected = grasps_json(reference.predict(example_array("sink"), "hand me the cup"))
    assert_same_grasps(doc["grasps"], expected["grasps"])
    heat = Image.open(io.BytesIO(base64.b64decode(doc["heatmap_png_b64"])))
    assert heat.mode == "L" and heat.size == (W, H)
    assert np.asarray(heat).max() / 255 == pytest.approx(doc["heatmap_max"], abs=1 / 255)


def test_openapi_documents_both_body_types(base):
    status, body, _ = get(base, "/openapi.json")
    spec = json.loads(body)
    content = spec["paths"]["/v1/grasps"]["post"]["requestBody"]["content"]
    assert status == 200 and {"multipart/form-data", "application/json"} <= set(content)
    assert "/v1/health" in spec["paths"]
    assert get(base, "/docs")[0] == 200


# ---- refusals -----------------------------------------------------------------------------------
WIDE = png_bytes(np.zeros((4, 2000, 3), np.uint8))  # tiny file, too many pixels across
OK = {"instruction": "pick up the mug"}

REFUSALS = [  # (name, fields, files, status, code)
    ("no image", OK, {}, 422, "missing_field"),
    ("image as text", {**OK, "image": "/etc/passwd"}, {}, 422, "invalid_field"),
    ("gif image", OK, {"image": ("a.gif", GIF)}, 415, "unsupported_media_type"),
    ("text as image", OK, {"image": ("a.png", b"not an image at all")}, 415, "unsupported_media_type"),
    ("truncated png", OK, {"image": ("a.png", KITCHEN[1][:400])}, 400, "invalid_image"),
    ("empty image", OK, {"image": ("a.png", b"")}, 400, "invalid_image"),
    ("too wide", OK, {"image": ("a.png", WIDE)}, 422, "image_too_large"),
    ("no instruction", {}, {"image": KITCHEN}, 422, "missing_field"),
    ("blank instruction", {"instruction": "  \t "}, {"image": KITCHEN}, 422, "invalid_instruction"),
    ("long instruction", {"instruction": "grasp " * 30}, {"image": KITCHEN}, 422, "invalid_instruction"),
    ("top_k 0", {**OK, "top_k": "0"}, {"image": KITCHEN}, 422, "invalid_top_k"),
    ("top_k too big", {**OK, "top_k": "6"}, {"image": KITCHEN}, 422, "invalid_top_k"),
    ("top_k text", {**OK, "top_k": "three"}, {"image": KITCHEN}, 422, "invalid_top_k"),
    ("top_k float", {**OK, "top_k": "2.5"}, {"image": KITCHEN}, 422, "invalid_top_k"),
    ("bad heatmap", {**OK, "heatmap": "maybe"}, {"image": KITCHEN}, 422, "invalid_field"),
    ("unknown field", {**OK, "model": "/etc"}, {"image": KITCHEN}, 422, "unknown_field"),
    ("depth alone", OK, {"image": KITCHEN, "depth": ("d.png", depth_png())}, 422, "missing_field"),
    ("calibration alone", {**OK, "calibration": json.dumps(CALIBRATION)}, {"image": KITCHEN}, 422, "missing_field"),
    ("depth wrong size", {**OK, "calibration": json.dumps(CALIBRATION)},
     {"image": KITCHEN, "depth": ("d.png", depth_png(shape=(240, 320)))}, 422, "depth_shape_mismatch"),
    ("8-bit depth", {**OK, "calibration": json.dumps(CALIBRATION)},
     {"image": KITCHEN, "depth": ("d.png", png_bytes(np.full((H, W), 80, np.uint8)))}, 422, "invalid_depth"),
    ("jpeg depth", {**OK, "calibration": json.dumps(CALIBRATION)},
     {"image": KITCHEN, "depth": ("d.jpg", b"\xff\xd8\xff\xe0" + bytes(100))}, 415, "unsupported_media_type"),
    ("pickled depth", {**OK, "calibration": json.dumps(CALIBRATION)},
     {"image": KITCHEN, "depth": ("d.npy", npy(np.array([[{"x": 1}]], dtype=object)))}, 422, "invalid_depth"),
    ("int64 depth", {**OK, "calibration": json.dumps(CALIBRATION)},
     {"image": KITCHEN, "depth": ("d.npy", npy(np.zeros((H, W), np.int64)))}, 422, "invalid_depth"),
    ("lying npy header", {**OK, "calibration": json.dumps(CALIBRATION)},
     {"image": KITCHEN, "depth": ("d.npy", npy(np.zeros((H, W), np.float32)).replace(b"(320, 320)", b"(900, 900)"))},
     400, "invalid_depth"),
    ("calibration not yaml", {**OK, "calibration": "camera: [unclosed"},
     {"image": KITCHEN, "depth": ("d.png", depth_png())}, 422, "invalid_calibration"),
    ("calibration is a path", {**OK, "calibration": "/etc/graspclip/calibration.yaml"},
     {"image": KITCHEN, "depth": ("d.png", depth_png())}, 422, "invalid_calibration"),
    ("calibration with aliases", {**OK, "calibration": "a: &x [1, 2]\nb: [*x, *x]\n"},
     {"image": KITCHEN, "depth": ("d.png", depth_png())}, 422, "invalid_calibration"),
    ("calibration missing keys", {**OK, "calibration": "camera: {}\n"},
     {"image": KITCHEN, "depth": ("d.png", depth_png())}, 422, "invalid_calibration"),
    ("depth in metres declared mm", {**OK, "calibration": json.dumps(CALIBRATION)},
     {"image": KITCHEN, "depth": ("d.npy", npy(np.full((H, W), 0.8, np.float32)))}, 422, "invalid_depth"),
]


@pytest.mark.parametrize("name, fields, files, status, code", REFUSALS, ids=[r[0] for r in REFUSALS])
def test_multipart_refusals(base, name, fields, files, status, code):
    got, doc = post_form(base, fields, files)
    assert (got, doc["error"]["code"]) == (status, code), doc
    assert isinstance(doc["error"]["message"], str) and doc["error"]["message"]
    assert "root:" not in doc["error"]["message"]  # nothing read from a path the client named


JSON_REFUSALS = [  # (name, body, content type, status, code)
    ("text/plain", b"hello", "text/plain", 415, "unsupported_media_type"),
    ("no content type", b"hello", None, 415, "unsupported_media_type"),
    ("not json", b"{not json", "application/json", 400, "invalid_json"),
    ("json list", b"[1, 2]", "application/json", 400, "invalid_json"),
    ("bad base64", json.dumps({**OK, "image_b64": "@@@@"}).encode(), "application/json", 400, "invalid_base64"),
    ("image_b64 number", json.dumps({**OK, "image_b64": 5}).encode(), "application/json", 422, "invalid_field"),
    ("instruction number", json.dumps({"instruction": 5, "image_b64": base64.b64encode(KITCHEN[1]).decode()}).encode(),
     "application/json", 422, "invalid_instruction"),
    ("top_k bool", json.dumps({**OK, "top_k": True, "image_b64": base64.b64encode(KITCHEN[1]).decode()}).encode(),
     "application/json", 422, "invalid_top_k"),
    ("unknown key", json.dumps({**OK, "image": "kitchen.png"}).encode(), "application/json", 422, "unknown_field"),
    ("multipart without boundary", b"abc", "multipart/form-data", 400, "invalid_multipart"),
    ("multipart part without name", b"--x\r\nContent-Disposition: form-data\r\n\r\nabc\r\n--x--\r\n",
     "multipart/form-data; boundary=x", 400, "invalid_multipart"),
]


@pytest.mark.parametrize("name, body, ctype, status, code", JSON_REFUSALS, ids=[r[0] for r in JSON_REFUSALS])
def test_body_refusals(base, name, body, ctype, status, code):
    got, doc = post(base, body, ctype)
    assert (got, doc["error"]["code"]) == (status, code), doc


def test_content_length_over_the_cap_is_refused_before_the_body(base):
    # Only the headers are sent: the answer must come without waiting for a gigabyte.
    conn = http.client.HTTPConnection(base.removeprefix("http://"), timeout=10)
    conn.putrequest("POST", "/v1/grasps")
    conn.putheader("Content-Type", "application/json")
    conn.putheader("Content-Length", str(10**9))
    conn.endheaders()
    response = conn.getresponse()
    assert response.status == 413 and json.loads(response.read())["error"]["code"] == "request_too_large"
    conn.close()


def test_a_streamed_body_is_cut_off_at_the_cap(base):
    chunk = b" " * (64 * 1024)  # JSON whitespace, chunked, no Content-Length: 25 chunks pass the cap
    conn = http.client.HTTPConnection(base.removeprefix("http://"), timeout=10)
    conn.request("POST", "/v1/grasps", body=iter([chunk] * 25), encode_chunked=True,
                 headers={"Content-Type": "application/json", "Transfer-Encoding": "chunked"})
    response = conn.getresponse()
    assert response.status == 413 and json.loads(response.read())["error"]["code"] == "request_too_large"
    conn.close()


def test_unknown_paths_and_methods(base):
    status, body, _ = get(base, "/v1/nothing")
    assert status == 404 and json.loads(body)["error"]["code"] == "not_found"
    assert get(base, "/static/../../pyproject.toml")[0] == 404
    assert get(base, "/examples/secret.png")[0] == 404
    status, doc = post(base, b"{}", "application/json", path="/v1/health")
    assert status == 405 and doc["error"]["code"] == "method_not_allowed"


# ---- gripper poses ------------------------------------------------------------------------------
def expected_pose(grasp: dict, depth: np.ndarray, calibration: dict):
    from graspclip.grasp import Grasp
    from graspclip.robot.calibration import calibration_from_dict
    from graspclip.robot.transforms import grasp_to_pose

    g = Grasp(grasp["x"], grasp["y"], grasp["theta"], grasp["width"], grasp["height"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # untrained widths exceed the stroke: clipped, as the service does
        return grasp_to_pose(g, depth, calibration_from_dict(calibration))


def check_poses(doc, depth, calibration):
    assert len(doc["poses"]) == len(doc["grasps"])
    for grasp, pose in zip(doc["grasps"], doc["poses"]):
        ref = expected_pose(grasp, depth, calibration)
        assert pose["position"] == pytest.approx(list(ref.position), abs=1e-9)
        assert pose["quaternion_wxyz"] == pytest.approx(list(ref.quaternion), abs=1e-9)
        assert pose["width"] == pytest.approx(ref.width) and pose["clipped"] == ref.clipped
        assert pose["position"][2] == pytest.approx(0.0, abs=1e-6)  # on the table top
        assert math.isclose(pose["yaw"], ref.yaw, abs_tol=1e-9)


def test_poses_from_a_16_bit_png_and_a_yaml_calibration(base):
    fields = {"instruction": "pick up the mug", "top_k": "2", "calibration": yaml.safe_dump(CALIBRATION)}
    status, doc = post_form(base, fields, {"image": KITCHEN, "depth": ("depth.png", depth_png())})
    assert status == 200, doc
    check_poses(doc, np.full((H, W), TABLE_MM, np.uint16), CALIBRATION)


def test_poses_from_npy_metres_and_a_json_calibration_object(base):
    calibration = {**CALIBRATION, "depth": {"units": "m", "scale": 1.0}}
    depth = np.full((H, W), TABLE_MM / 1000, np.float32)
    depth[:, :20] = 0  # holes are fine where no grasp is
    status, doc = post_json(base, {"image_b64": base64.b64encode(KITCHEN[1]).decode(), "instruction": "hand me the mug",
                                   "depth_b64": base64.b64encode(npy(depth)).decode(), "calibration": calibration})
    assert status == 200, doc
    check_poses(doc, depth, calibration)


def test_a_grasp_over_a_hole_gets_an_error_not_a_failed_request(base):
    depth = np.zeros((H, W), np.uint16)
    depth[:10, :10] = TABLE_MM  # valid depth only in a corner, far from every grasp
    status, doc = post_form(base, {**OK, "calibration": json.dumps(CALIBRATION)},
                            {"image": KITCHEN, "depth": ("d.png", png_bytes(depth))})
    assert status == 200, doc
    assert "no valid depth" in doc["poses"][0]["error"] and "position" not in doc["poses"][0]


def test_without_the_robot_module_poses_are_501(base, monkeypatch):
    def missing():
        raise ApiError(501, "poses_unavailable", "graspclip.robot is not installed")

    monkeypatch.setattr(poses, "_robot", missing)
    status, doc = post_form(base, {**OK, "calibration": json.dumps(CALIBRATION)},
                            {"image": KITCHEN, "depth": ("d.png", depth_png())})
    assert (status, doc["error"]["code"]) == (501, "poses_unavailable")
    assert post_form(base, OK, {"image": KITCHEN})[0] == 200  # pixel grasps still work


def test_an_unexpected_failure_is_a_500_and_the_server_lives_on(base, monkeypatch):
    def boom(model, req, look=None):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(inference, "run", boom)
    status, doc = post_form(base, OK, {"image": KITCHEN})
    assert (status, doc["error"]["code"]) == (500, "internal_error")
    monkeypatch.undo()
    assert post_form(base, OK, {"image": KITCHEN})[0] == 200
    assert get(base, "/v1/health")[0] == 200


def test_the_documented_top_down_calibration_gives_poses_on_the_table(base):
    from pathlib import Path

    calib = (Path(__file__).resolve().parent.parent / "examples" / "calibration" / "topdown.yaml").read_text()
    image = png_bytes(np.asarray(Image.open(io.BytesIO(KITCHEN[1])).convert("RGB").resize((640, 480))))
    depth = png_bytes(np.full((480, 640), 750, np.uint16))  # the camera is 0.75 m above the table
    status, doc = post_form(base, {**OK, "top_k": "2", "calibration": calib},
                            {"image": ("rgb.png", image), "depth": ("depth.png", depth)})
    assert status == 200, doc
    for grasp, pose in zip(doc["grasps"], doc["poses"]):
        assert pose["position"][2] == pytest.approx(0.0, abs=1e-6)
        # image right is robot -y, image down is robot -x (the file's comments); centre (320.5, 240.5) -> (0.5, 0)
        assert pose["position"][1] == pytest.approx(-(grasp["x"] - 320.5) * 0.75 / 615.0, abs=1e-6)
        assert pose["position"][0] == pytest.approx(0.5 - (grasp["y"] - 240.5) * 0.75 / 615.0, abs=1e-6)


def test_with_a_second_look_the_service_answers_what_the_library_does_with_it():
    """``graspclip serve --second-look``: every answer reranked as ``SecondLook.predict`` reranks it."""
    from helpers.looks import reordering_look

    reference = tiny_model_copy()
    image, text = example_array("kitchen"), "pick up the mug"
    look = reordering_look(reference, image, text)
    plain = grasps_json(reference.predict(image, text, top_k=3))["grasps"]
    expected = grasps_json(look.predict(reference, image, text, top_k=3))["grasps"]
    assert expected[0] == plain[2]  # this look does reorder: the test can fail
    with serving(create_app(tiny_models(1), LIMITS, look=look)) as url:
        status, doc = post_form(url, {"instruction": text, "top_k": "3"}, {"image": KITCHEN})
        health = json.loads(get(url, "/v1/health")[1])
    assert status == 200, doc
    assert_same_grasps(doc["grasps"], expected, abs_tol=1e-4)
    assert health["second_look"] is True
