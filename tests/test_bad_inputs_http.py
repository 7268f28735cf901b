"""The HTTP service fed hostile-but-fair requests, as tables: bodies the app refuses, raw bytes the
HTTP layer refuses, and clients that stall or leave. Every answer is a 4xx in the documented JSON
error shape, every (status, code) is in docs/serving.md's table, and the log holds no traceback.
The server runs as `graspclip serve` runs it (``http_protocol``). Add a row to add a case.
"""

from __future__ import annotations

import base64
import json
import logging
import re
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")

from graspclip.images import MIN_IMAGE_SIDE  # noqa: E402
from graspclip.serve import inference  # noqa: E402
from graspclip.serve.app import create_app  # noqa: E402
from graspclip.serve.limits import MAX_INT_DIGITS, ServeLimits  # noqa: E402
from graspclip.serve.server import http_protocol  # noqa: E402
from helpers.serve import example, free_port, get, multipart, png_bytes, post, tiny_models  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest.py

DOCS = Path(__file__).resolve().parent.parent / "docs" / "serving.md"
TIMEOUT_S = 3.0  # --timeout of the server under test: short, so a stalled body is cut off quickly
SLACK_S = 5.0  # what a loaded 2-core machine may add to it
KITCHEN = example()
H = W = 320
CALIBRATION = {"camera": {"image_size": [W, H], "intrinsics": {"fx": 400.0, "fy": 400.0, "cx": 160.0, "cy": 160.0},
                          "extrinsics": [[1, 0, 0, 0.5], [0, -1, 0, 0], [0, 0, -1, 0.8], [0, 0, 0, 1]]},
               "depth": {"units": "mm", "scale": 1.0}, "gripper": {"stroke_m": 0.085, "jaw_size_m": 0.022}}


@pytest.fixture(scope="module")
def server():
    """(base URL, port), uvicorn serving as `graspclip serve` does, on a free loopback port."""
    import uvicorn

    port = free_port()
    config = uvicorn.Config(create_app(tiny_models(), ServeLimits(timeout_s=TIMEOUT_S)), host="127.0.0.1", port=port,
                            log_level="info", http=http_protocol())
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not srv.started:
        assert time.monotonic() < deadline and thread.is_alive(), "the server did not start"
        time.sleep(0.02)
    yield f"http://127.0.0.1:{port}", port
    srv.should_exit = True
    thread.join(30)


@pytest.fixture
def log(caplog):
    """caplog, also hearing uvicorn's loggers (which do not propagate to the root logger)."""
    caplog.set_level(logging.INFO)
    uvicorn_log = logging.getLogger("uvicorn")
    uvicorn_log.addHandler(caplog.handler)
    yield caplog
    uvicorn_log.removeHandler(caplog.handler)


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


def json_body(**fields) -> bytes:
    return json.dumps({"image_b64": b64(KITCHEN), "instruction": "pick up the mug", **fields}).encode()


def form(fields: dict, files: dict | None = None) -> tuple[bytes, str]:
    return multipart({"instruction": "pick up the mug", **fields}, {"image": ("scene.png", KITCHEN), **(files or {})})


def npy(array: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, array)
    return buf.getvalue()


DEPTH_PNG = png_bytes(np.full((H, W), 800, np.uint16))
LONG = "9" * 5000
DEEP = b"[" * 200_000 + b"]" * 200_000

BODY_CASES = [  # (name, body, content type, status, code)
    ("JSON nested 200000 deep", DEEP, "application/json", 400, "invalid_json"),
    ("JSON object nested deep", b'{"a":' * 100_000 + b"1" + b"}" * 100_000, "application/json", 400, "invalid_json"),
    ("top_k of 5000 digits (JSON)", json_body()[:-1] + f', "top_k": {LONG}}}'.encode(), "application/json",
     422, "invalid_field"),
    ("negative top_k of 5000 digits (JSON)", json_body()[:-1] + f', "top_k": -{LONG}}}'.encode(), "application/json",
     422, "invalid_field"),
    ("top_k of 5000 digits (form)", *form({"top_k": LONG}), 422, "invalid_top_k"),
    ("instruction of NULs (JSON)", json_body(instruction="\x00" * 20), "application/json", 422, "invalid_instruction"),
    ("instruction of control characters (form)", *form({"instruction": "\x01\x02\x1b\x7f"}), 422,
     "invalid_instruction"),
    ("instruction of zero-width spaces", json_body(instruction="\u200b\u200b"), "application/json", 422,
     "invalid_instruction"),
    ("1x1 image", json_body(image_b64=b64(png_bytes(np.zeros((1, 1, 3), np.uint8)))), "application/json", 422,
     "image_too_small"),
    (f"{MIN_IMAGE_SIDE - 1} px wide image", json_body(image_b64=b64(png_bytes(np.zeros((64, MIN_IMAGE_SIDE - 1, 3),
                                                                                       np.uint8)))),
     "application/json", 422, "image_too_small"),
    ("truncated depth .npy", *form({"calibration": json.dumps(CALIBRATION)},
                                   {"depth": ("d.npy", npy(np.zeros((H, W), np.float32))[:1000])}), 400, "invalid_depth"),
    ("calibration nested 30000 deep", *form({"calibration": "[" * 30_000}, {"depth": ("d.png", DEPTH_PNG)}), 422,
     "invalid_calibration"),
    ("calibration with a 5000-digit number", *form({"calibration": f"camera: {{fx: {LONG}}}\n"},
                                                   {"depth": ("d.png", DEPTH_PNG)}), 422, "invalid_calibration"),
]


def raw_request(port: int, data: bytes, read_timeout: float) -> tuple[bytes, float]:
    """Send ``data`` as is and read until the server closes; (bytes received, seconds taken)."""
    with socket.create_connection(("127.0.0.1", port), timeout=read_timeout) as s:
        s.sendall(data)
        start, out = time.monotonic(), b""
        while True:
            chunk = s.recv(65536)  # a socket.timeout here fails the test: the server held on
            if not chunk:
                return out, time.monotonic() - start
            out += chunk


def post_head(content_length: str, body: bytes = b"") -> bytes:
    return (f"POST /v1/grasps HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
            f"Content-Length: {content_length}\r\n\r\n").encode() + body


RAW_CASES = [  # (name, bytes sent, status, code): answered, then the connection closed
    ("garbage request line", b"GARBAGE\r\n\r\n", 400, "invalid_http"),
    ("Content-Length not a number", post_head("abc"), 400, "invalid_http"),
    ("header without a colon", b"POST /v1/grasps HTTP/1.1\r\nHost: x\r\nnot a header\r\n\r\n", 400, "invalid_http"),
    ("NUL in the request line", b"GET /\x00 HTTP/1.1\r\nHost: x\r\n\r\n", 400, "invalid_http"),
    ("body announced, never sent", post_head("1000", b"{"), 408, "body_timeout"),
]


def error_of(response: bytes) -> tuple[int, str, dict]:
    head, _, body = response.partition(b"\r\n\r\n")
    status = int(head.split()[1])
    ctype = re.search(rb"(?im)^content-type:\s*([^;\r\n]+)", head)
    return status, ctype.group(1).decode() if ctype else "", json.loads(body)


@pytest.mark.parametrize("name, body, ctype, status, code", BODY_CASES, ids=[c[0] for c in BODY_CASES])
def test_bad_bodies(server, name, body, ctype, status, code):
    got, doc = post(server[0], body, ctype)
    assert (got, doc["error"]["code"]) == (status, code), doc
    message = doc["error"]["message"]
    assert message and len(message) < 400 and LONG not in message  # short, and no echo of the megabytes sent


@pytest.mark.parametrize("name, data, status, code", RAW_CASES, ids=[c[0] for c in RAW_CASES])
def test_bad_raw_requests(server, name, data, status, code):
    response, seconds = raw_request(server[1], data, read_timeout=TIMEOUT_S + SLACK_S)
    got, ctype, doc = error_of(response)
    assert (got, ctype, doc["error"]["code"]) == (status, "application/json", code), response
    assert seconds < TIMEOUT_S + SLACK_S and doc["error"]["message"]


def test_a_client_that_leaves_mid_body_leaves_no_traceback(server, log):
    caplog = log
    with socket.create_connection(("127.0.0.1", server[1]), timeout=10) as s:
        s.sendall(post_head("1000", b'{"instruction": '))
        time.sleep(0.5)  # the server is reading the body when the client goes
    deadline = time.monotonic() + 10
    while not any("disconnected" in r.getMessage() for r in caplog.records) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert any(r.levelno == logging.INFO and "disconnected" in r.getMessage() for r in caplog.records)
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info], caplog.text
    assert get(server[0], "/v1/health")[0] == 200


def test_a_bug_is_one_json_500_and_one_traceback(server, log, monkeypatch):
    def boom(model, req, look=None):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(inference, "run", boom)
    caplog = log
    got, doc = post(server[0], json_body(), "application/json")
    assert (got, doc["error"]["code"]) == (500, "internal_error")
    tracebacks = [r for r in caplog.records if r.exc_info]
    assert len(tracebacks) == 1 and "kaboom" in str(tracebacks[0].exc_info[1]), caplog.text


def documented_errors() -> set[tuple[int, str]]:
    """(status, code) pairs of docs/serving.md's error table."""
    section = DOCS.read_text().split("### Errors", 1)[1].split("\n#", 1)[0]
    pairs = set()
    for row in re.findall(r"^\| ([\d /]+) \| (.+?) \|", section, flags=re.M):
        statuses = [int(s) for s in row[0].split("/")]
        codes = re.findall(r"`([a-z0-9_]+)`", row[1])
        pairs |= {(s, c) for s in statuses for c in codes}
    return pairs


def test_every_refusal_is_documented():
    from test_serve_api import JSON_REFUSALS, REFUSALS

    provoked = {(c[-2], c[-1]) for c in BODY_CASES + RAW_CASES + REFUSALS + JSON_REFUSALS}
    provoked |= {(500, "internal_error"), (413, "request_too_large")}
    assert provoked - documented_errors() == set()


def test_the_form_top_k_message_is_short(server):
    got, doc = post(server[0], *form({"top_k": LONG}))
    assert got == 422 and "5000 characters" in doc["error"]["message"]
    got, doc = post(server[0], json_body()[:-1] + f', "top_k": {LONG}}}'.encode(), "application/json")
    assert f"5000 digits; no field takes more than {MAX_INT_DIGITS}" in doc["error"]["message"]
