"""What a worker does with a request, and how the workers' models are loaded.

``load_models`` loads the model once and deep-copies it per worker (a copy takes a fraction
of a second; building each from its encoder packages takes seconds). ``run`` is the job a
worker executes: encode, predict (and rerank by the second look, with ``--second-look``), and
optionally the heatmap PNG and the gripper poses.
"""

from __future__ import annotations

import base64
import copy
import io
import os
from typing import Any

import numpy as np

from ..inference import grasps_json
from ..reranking import predict_with
from .inputs import GraspRequest
from .poses import gripper_poses

HEATMAP_LEVELS = 255  # the heatmap PNG is 8-bit grey: pixel / 255 = grasp quality


def configure_threads(workers: int) -> int:
    """Give each worker's torch an equal share of the cores; returns the threads per worker.

    torch's intra-op pool is per process; with several workers running at once, more threads
    than cores makes every inference slower (measured: 40 ms alone, > 1 s oversubscribed on a
    busy 2-core machine), so the share is rounded down and at least one.
    """
    import torch

    threads = max(1, (os.cpu_count() or 1) // max(1, workers))
    torch.set_num_threads(threads)
    return threads


def load_models(model_dir: str | os.PathLike | None, workers: int) -> list[Any]:
    """``workers`` independent copies of the model in ``model_dir`` (None: the shipped model)."""
    from ..models.graspclip import GraspCLIP

    first = GraspCLIP.from_pretrained(model_dir)
    return [first] + [copy.deepcopy(first) for _ in range(workers - 1)]


def quality_in_original(transform: Any, quality: np.ndarray) -> np.ndarray:
    """The quality map (letterboxed input frame, map resolution) over the original image."""
    return np.asarray(transform.map_to_original(quality), np.float32)


def heatmap_png(quality: np.ndarray) -> bytes:
    from PIL import Image

    grey = np.round(np.clip(quality, 0.0, 1.0) * HEATMAP_LEVELS).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(grey).save(buf, format="PNG")
    return buf.getvalue()


def run(model: Any, req: GraspRequest, look: Any = None) -> dict:
    """One request on one worker's model (and the service's second look, if it has one: one for every
    worker, since it keeps no state between calls; the caches it uses are each worker's model's) ->
    the response body."""
    encoding = model.encode_image(req.image)
    grasps, maps = predict_with(model, look, req.image, req.instruction, req.top_k, encoding=encoding,
                                return_maps=True)
    body = grasps_json(grasps)
    body["image_size"] = list(req.image_size)
    if req.heatmap:
        quality = quality_in_original(encoding.transform, maps["quality"])
        body["heatmap_png_b64"] = base64.b64encode(heatmap_png(quality)).decode("ascii")
        body["heatmap_max"] = float(quality.max()) if quality.size else 0.0
    if req.depth is not None:
        body["poses"] = gripper_poses(grasps, req.depth, req.calibration)
    return body
