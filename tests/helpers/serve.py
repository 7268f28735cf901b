"""Helpers for the serving, client and ONNX tests: one small seeded model per test run, a
server on a free loopback port, and request builders. (No tests here. The ``one_torch_thread``
fixture these modules use, torch on one thread per worker as ``graspclip serve`` sets it, is in
conftest.py.)"""

from __future__ import annotations

import atexit
import contextlib
import functools
import io
import json
import shutil
import socket
import tempfile
import threading
import time
import urllib.error
import urllib.request
import uuid
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

EXAMPLES = Path(__file__).resolve().parents[2] / "src" / "graspclip" / "serve" / "static" / "examples"
# The cpu preset at 128 px: the real architecture (random encoder, seeded), small enough that
# building, copying and exporting it fits the tests' time budget on a shared 2-core machine.
TINY = dict(encoder="random", input_size=128, map_size=64)
START_TIMEOUT_S = 30
HTTP_TIMEOUT_S = 60


@functools.cache
def _tiny() -> tuple:
    """(saved directory, the built model): an untrained-but-seeded GraspCLIP, built once per run."""
    import torch

    from graspclip.models import GraspCLIP, ModelConfig

    torch.manual_seed(0)
    root = Path(tempfile.mkdtemp(prefix="graspclip-tiny-"))
    atexit.register(shutil.rmtree, root, True)
    model = GraspCLIP(ModelConfig.from_preset("cpu", **TINY)).eval()
    return model.save_pretrained(root / "model"), model


def tiny_model_dir() -> Path:
    return _tiny()[0]


def tiny_model_copy():
    """A private copy (what ``serve.inference.load_models`` gives each worker, without reloading:
    building the random encoder again costs seconds)."""
    import copy

    return copy.deepcopy(_tiny()[1])


@functools.cache
def tiny_models(workers: int = 2) -> tuple:
    """``workers`` independent copies, as ``graspclip serve`` gives its workers."""
    return tuple(tiny_model_copy() for _ in range(workers))


def example(name: str = "kitchen") -> bytes:
    return (EXAMPLES / f"{name}.png").read_bytes()


def example_array(name: str = "kitchen") -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(example(name))))


def png_bytes(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def _gif() -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", (4, 4), (200, 10, 10)).save(buf, format="GIF")
    return buf.getvalue()


GIF = _gif()  # an image browsers show and PIL reads, which the service refuses (PNG / JPEG only)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def serving(app):
    """uvicorn serving ``app`` on a free loopback port in a thread; yields the base URL."""
    import uvicorn

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + START_TIMEOUT_S
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("the server did not start")
        time.sleep(0.02)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(START_TIMEOUT_S)


def multipart(fields: dict, files: dict) -> tuple[bytes, str]:
    """(body, content type) for text ``fields`` and ``files`` {name: (filename, bytes)}."""
    boundary = uuid.uuid4().hex
    out = io.BytesIO()
    for name, value in fields.items():
        out.write(f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"\r\n\r\n{value}\r\n'.encode())
    for name, (filename, data) in files.items():
        out.write(f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"; filename="{filename}"\r\n'
                  f"Content-Type: application/octet-stream\r\n\r\n".encode() + data + b"\r\n")
    out.write(f"--{boundary}--\r\n".encode())
    return out.getvalue(), f"multipart/form-data; boundary={boundary}"


def post(base: str, body: bytes, content_type: str | None, path: str = "/v1/grasps", headers=None):
    """(status, parsed JSON) of a POST; error statuses are returned, not raised."""
    h = dict(headers or {})
    if content_type:
        h["Content-Type"] = content_type
    req = urllib.request.Request(base + path, data=body, method="POST", headers=h)
    try:
        with urllib.request.urlopen(req, timeout=HTTP_TIMEOUT_S) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"{}")


def post_form(base: str, fields: dict, files: dict):
    return post(base, *multipart(fields, files))


def post_json(base: str, doc: dict):
    return post(base, json.dumps(doc).encode(), "application/json")


def get(base: str, path: str):
    try:
        with urllib.request.urlopen(base + path, timeout=HTTP_TIMEOUT_S) as r:
            return r.status, r.read(), r.headers.get_content_type()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read(), exc.headers.get_content_type()


def assert_same_grasps(got: list[dict], expected: list[dict], abs_tol: float = 1e-6) -> None:
    """Grasp lists equal field by field (float noise allowed: thread counts change summation order)."""
    assert len(got) == len(expected)
    for a, b in zip(got, expected):
        assert set(a) >= set(b)
        for key in b:
            assert a[key] == pytest.approx(b[key], abs=abs_tol), (key, a, b)
