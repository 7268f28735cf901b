"""A client for ``graspclip serve``, for the robot side: standard library only (numpy optional).

    from graspclip.client import GraspClient
    client = GraspClient("http://127.0.0.1:8000")
    client.health()                                   # {"model_loaded": true, "encoder": ..., ...}
    grasps = client.predict("scene.png", "use the knife to cut the apple", top_k=3)
    grasps[0]                                         # {"x", "y", "theta", "width", "height", "score"}
    grasps = client.predict("scene.png", "hand me the mug", depth="depth.png", calibration="calib.yaml")
    grasps[0]["pose"]                                 # {"position", "quaternion_wxyz", "yaw", "width", ...}

This file imports nothing from graspclip, so it can also be copied onto a robot computer on
its own. Images and depth may be a path, bytes, or (with numpy) an array; the calibration a
path to its YAML file, its text as bytes, or a dict.
"""

from __future__ import annotations

import io
import json
import os
import struct
import time
import urllib.error
import urllib.request
import uuid
import zlib
from typing import Any

DEFAULT_TIMEOUT_S = 60.0  # above the server's default per-request timeout (30 s): its 504 arrives first
DEFAULT_RETRIES = 2  # retries on 503 (the server's queue was full), waiting its Retry-After
MAX_RETRY_WAIT_S = 10.0


class GraspServiceError(Exception):
    """The service refused a request: ``status`` (HTTP), ``code`` (stable name) and ``message``."""

    def __init__(self, status: int, code: str, message: str):
        super().__init__(f"{status} {code}: {message}")
        self.status, self.code, self.message = status, code, message


# ---- encoding what is sent ------------------------------------------------------------------------
def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_from_array(array) -> bytes:
    """A uint8 (H, W) grey / (H, W, 3) RGB array, or a uint16 (H, W) depth image, as PNG bytes."""
    import numpy as np

    a = np.ascontiguousarray(array)
    if a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3:
        color, depth = 2, 8
    elif a.dtype == np.uint8 and a.ndim == 2:
        color, depth = 0, 8
    elif a.dtype == np.uint16 and a.ndim == 2:
        color, depth, a = 0, 16, a.astype(">u2")  # PNG stores 16-bit samples big-endian
    else:
        raise ValueError(f"cannot send a {a.dtype} array of shape {a.shape} as PNG: use uint8 (H, W[, 3]) "
                         "or uint16 (H, W)")
    h, w = a.shape[:2]
    rows = a.reshape(h, -1).tobytes()
    stride = len(rows) // h
    raw = b"".join(b"\x00" + rows[i * stride:(i + 1) * stride] for i in range(h))  # filter 0 per row
    header = struct.pack(">IIBBBBB", w, h, depth, color, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", header) + _png_chunk(b"IDAT", zlib.compress(raw, 6))
            + _png_chunk(b"IEND", b""))


def _image_bytes(image) -> bytes:
    if isinstance(image, (bytes, bytearray)):
        return bytes(image)
    if isinstance(image, (str, os.PathLike)):
        with open(image, "rb") as f:
            return f.read()
    return png_from_array(image)  # an array (needs numpy)


def _depth_bytes(depth) -> bytes:
    if isinstance(depth, (bytes, bytearray, str, os.PathLike)):
        return _image_bytes(depth)
    import numpy as np

    a = np.asarray(depth)
    if a.dtype == np.uint16:
        return png_from_array(a)
    buf = io.BytesIO()
    np.save(buf, a.astype(np.float32) if a.dtype != np.float64 else a, allow_pickle=False)
    return buf.getvalue()


def _calibration_text(calibration) -> str:
    if isinstance(calibration, dict):
        return json.dumps(calibration)
    if isinstance(calibration, (bytes, bytearray)):
        return bytes(calibration).decode("utf-8")
    with open(calibration, encoding="utf-8") as f:  # a path on *this* machine; the server reads no paths
        return f.read()


def _multipart(fields: dict[str, str], files: dict[str, tuple[str, bytes]]) -> tuple[bytes, str]:
    boundary = uuid.uuid4().hex
    parts = []
    for name, value in fields.items():
        parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"\r\n\r\n'.encode()
                     + value.encode("utf-8") + b"\r\n")
    for name, (filename, data) in files.items():
        parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"; filename="{filename}"\r\n'
                     "Content-Type: application/octet-stream\r\n\r\n".encode() + data + b"\r\n")
    parts.append(f"--{boundary}--\r\n".encode())
    return b"".join(parts), f"multipart/form-data; boundary={boundary}"


# ---- the client -----------------------------------------------------------------------------------
class GraspClient:
    def __init__(self, url: str = "http://127.0.0.1:8000", timeout: float = DEFAULT_TIMEOUT_S,
                 retries: int = DEFAULT_RETRIES):
        self.url = url.rstrip("/")
        self.timeout = timeout
        self.retries = retries

    def _call(self, method: str, path: str, body: bytes | None = None, content_type: str | None = None) -> Any:
        headers = {"Accept": "application/json"}
        if content_type:
            headers["Content-Type"] = content_type
        for attempt in range(self.retries + 1):
            request = urllib.request.Request(self.url + path, data=body, method=method, headers=headers)
            try:
                with urllib.request.urlopen(request, timeout=self.timeout) as response:
                    return json.loads(response.read())
            except urllib.error.HTTPError as exc:
                error = self._error(exc)
                if exc.code != 503 or attempt == self.retries:
                    raise error from None
                time.sleep(min(float(exc.headers.get("Retry-After") or 1), MAX_RETRY_WAIT_S))
        raise AssertionError("unreachable")

    @staticmethod
    def _error(exc: urllib.error.HTTPError) -> GraspServiceError:
        try:
            detail = json.loads(exc.read())["error"]
            return GraspServiceError(exc.code, detail["code"], detail["message"])
        except (ValueError, KeyError, TypeError):
            return GraspServiceError(exc.code, "http_error", str(exc.reason))

    def health(self) -> dict:
        return self._call("GET", "/v1/health")

    def predict_response(self, image, instruction: str, top_k: int = 1, depth=None, calibration=None,
                         heatmap: bool = False) -> dict:
        """The whole response: ``grasps``, ``image_size``, and ``poses`` / ``heatmap_png_b64`` when asked."""
        fields = {"instruction": instruction, "top_k": str(int(top_k)), "heatmap": "true" if heatmap else "false"}
        files = {"image": ("image", _image_bytes(image))}
        if depth is not None:
            files["depth"] = ("depth", _depth_bytes(depth))
        if calibration is not None:
            fields["calibration"] = _calibration_text(calibration)
        body, content_type = _multipart(fields, files)
        return self._call("POST", "/v1/grasps", body, content_type)

    def predict(self, image, instruction: str, top_k: int = 1, depth=None, calibration=None) -> list[dict]:
        """Ranked grasps (pixels), best first; with depth and calibration each has its robot ``pose``
        (or ``pose_error`` where no depth lies under it)."""
        doc = self.predict_response(image, instruction, top_k, depth, calibration)
        grasps = [dict(g) for g in doc["grasps"]]
        for grasp, pose in zip(grasps, doc.get("poses") or ()):
            if "error" in pose:
                grasp["pose_error"] = pose["error"]
            else:
                grasp["pose"] = pose
        return grasps
