"""Response shapes, for the OpenAPI document at /openapi.json and /docs.

The grasp list is ``graspclip.inference.grasps_json``'s shape, the one documented
output of graspclip; the service adds fields beside it, never inside it.
"""

from __future__ import annotations

from pydantic import BaseModel, Field


class GraspOut(BaseModel):
    x: float = Field(description="centre, pixels from the left of the original image")
    y: float = Field(description="centre, pixels from the top (y grows down)")
    theta: float = Field(description="closing axis, radians counter-clockwise on screen, [-pi/2, pi/2)")
    width: float = Field(description="opening, pixels")
    height: float = Field(description="jaw size, pixels")
    score: float = Field(description="smoothed grasp quality at the centre, [0, 1]")


class PoseOut(BaseModel):
    position: list[float] | None = Field(None, description="tool centre point, metres, robot frame")
    quaternion_wxyz: list[float] | None = Field(None, description="gripper frame -> robot frame (w, x, y, z)")
    yaw: float | None = Field(None, description="closing axis about robot +z, radians")
    width: float | None = Field(None, description="opening, metres, clipped to the gripper stroke")
    requested_width: float | None = Field(None, description="opening before clipping, metres")
    clipped: bool | None = None
    pregrasp_position: list[float] | None = Field(None, description="backed off along the approach axis")
    error: str | None = Field(None, description="why this grasp has no pose (e.g. no depth under it)")


class GraspsResponse(BaseModel):
    grasps: list[GraspOut] = Field(description="best first")
    image_size: list[int] = Field(description="[width, height] of the image received")
    heatmap_png_b64: str | None = Field(None, description="with heatmap=true: 8-bit grey PNG at the image's "
                                                          "size, pixel / 255 = grasp quality")
    heatmap_max: float | None = None
    poses: list[PoseOut] | None = Field(None, description="with depth and calibration: one per grasp, in order")


class ErrorDetail(BaseModel):
    code: str
    message: str


class ErrorResponse(BaseModel):
    error: ErrorDetail


class HealthResponse(BaseModel):
    status: str
    model_loaded: bool
    encoder: str
    preset: str
    input_size: int
    version: str
    workers: int
    threads_per_worker: int
    busy: int
    waiting: int
    queue_size: int
    timeout_s: float
    poses_available: bool
    second_look: bool = False


class Example(BaseModel):
    id: str
    name: str
    image_url: str
    instructions: list[str]


# The request body of POST /v1/grasps (parsed by hand, to cap its size while it streams in).
REQUEST_BODY = {
    "required": True,
    "content": {
        "multipart/form-data": {"schema": {
            "type": "object", "required": ["image", "instruction"],
            "properties": {
                "image": {"type": "string", "format": "binary", "description": "PNG or JPEG"},
                "instruction": {"type": "string", "example": "use the knife to cut the apple"},
                "top_k": {"type": "integer", "default": 1, "minimum": 1},
                "heatmap": {"type": "boolean", "default": False},
                "depth": {"type": "string", "format": "binary",
                          "description": "16-bit PNG or .npy (uint16/float32/float64), the image's size"},
                "calibration": {"type": "string", "description": "calibration YAML or JSON (docs/calibration.md)"},
            }}},
        "application/json": {"schema": {
            "type": "object", "required": ["image_b64", "instruction"],
            "properties": {
                "image_b64": {"type": "string", "description": "base64 PNG or JPEG (a data: URL is accepted)"},
                "instruction": {"type": "string"},
                "top_k": {"type": "integer", "default": 1, "minimum": 1},
                "heatmap": {"type": "boolean", "default": False},
                "depth_b64": {"type": "string", "description": "base64 16-bit PNG or .npy"},
                "calibration": {"oneOf": [{"type": "string"}, {"type": "object"}]},
            }}},
    },
}
