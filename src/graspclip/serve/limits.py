"""Every limit the grasp service enforces, as named defaults in one frozen dataclass.

The service is meant for a robot cell's local network, but it must survive a careless or
hostile client: each limit bounds memory, CPU or time per request, and breaking one gives a
4xx JSON error instead of work. ``ServeLimits`` is passed to ``create_app`` so tests can
shrink them; ``graspclip serve`` exposes the ones an operator tunes (workers, timeout). The
timeout covers a whole request: reading its body (a 408 past it), queueing and inference (504).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..images import MAX_IMAGE_SIDE

MIB = 1024 * 1024

# A 1280 x 960 RGB PNG of a cluttered table is ~2-3 MiB, and a 16-bit depth PNG about as much;
# 16 MiB leaves room for both plus base64's 4/3 in JSON, and bounds what one request can pin.
MAX_REQUEST_BYTES = 16 * MIB
# The largest image side is graspclip.images.MAX_IMAGE_SIDE, the CLI's limit too (one constant).
# all-MiniLM and CLIP read at most 77 tokens (~ 300 characters of English); longer text is noise.
MAX_INSTRUCTION_CHARS = 300
MAX_TOP_K = 20  # more grasps than this are not distinct peaks on a 320-px scene
# Integers in a JSON body: no field takes more digits (top_k <= 20, calibration sizes are pixels).
# Python refuses to convert over 4300 digits, and converting fewer is quadratic: refuse early.
MAX_INT_DIGITS = 18
MAX_CALIBRATION_BYTES = 64 * 1024  # a calibration YAML is ~1 KB
MAX_FORM_FIELDS = 8  # instruction, top_k, heatmap, calibration, and slack for clients' extras
MAX_FORM_FILES = 3  # image, depth, and a calibration sent as a file
DEFAULT_TIMEOUT_S = 30.0  # per request, queueing included: a robot would rather retry than wait
DEFAULT_QUEUE_SIZE = 16  # requests waiting for a worker; beyond this the service answers 503
# Decoding runs before a request reaches the worker queue; bounding it keeps a burst of large
# images from decoding at once (a flat 8192 x 8192 PNG fits in 16 MiB and decodes to 192 MiB, so
# 4 at once is under 800 MB; photos that size do not fit the body cap).
MAX_CONCURRENT_DECODES = 4


# Default workers: one per core up to this many. Several single-threaded workers served 1.6x
# the requests of one two-threaded worker on a busy 2-core machine (docs/serving.md); past a
# few, each further copy of the model (~100-200 MB) buys little, so the rest go to threads.
MAX_DEFAULT_WORKERS = 4


def default_workers() -> int:
    return max(1, min(os.cpu_count() or 1, MAX_DEFAULT_WORKERS))


@dataclass(frozen=True)
class ServeLimits:
    max_request_bytes: int = MAX_REQUEST_BYTES
    max_image_side: int = MAX_IMAGE_SIDE
    max_instruction_chars: int = MAX_INSTRUCTION_CHARS
    max_top_k: int = MAX_TOP_K
    max_calibration_bytes: int = MAX_CALIBRATION_BYTES
    timeout_s: float = DEFAULT_TIMEOUT_S
    queue_size: int = DEFAULT_QUEUE_SIZE

    def __post_init__(self) -> None:
        for name in ("max_request_bytes", "max_image_side", "max_instruction_chars", "max_top_k",
                     "max_calibration_bytes", "queue_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not self.timeout_s > 0:
            raise ValueError(f"timeout_s must be > 0, got {self.timeout_s}")
