"""Planar grasp rectangles in image pixels.

Angle convention (the one place it is defined; every importer/exporter converts to it):

* Pixel coordinates: ``x`` grows to the right, ``y`` grows *down* (row index), origin at the
  top-left corner of the image. Coordinates are continuous: pixel (col, row) covers
  ``[col, col+1) x [row, row+1)``, so its centre is at ``(col + 0.5, row + 0.5)``.
* ``theta`` is the direction of the gripper's *closing axis* (the direction the fingers move,
  along which ``width`` is measured), in radians, measured **counter-clockwise as seen on the
  screen** from the +x axis. Because y points down, the closing axis as a pixel vector is
  ``(cos theta, -sin theta)``.
* A parallel-jaw grasp is symmetric under a half turn, so ``theta`` is defined modulo pi and
  normalised to ``[-pi/2, pi/2)``.
* ``width`` is the opening (along the closing axis), ``height`` the jaw size (across it).

This matches GR-ConvNet's Cornell handling. Jacquard's ``theta_deg`` is measured the other way
(clockwise on screen) and is negated on import/export (:meth:`Grasp.from_jacquard`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Iterable, Sequence

import numpy as np

HALF_TURN = math.pi
IOU_GRID_PX = 1e-6  # snapping grid of the exact polygon overlay, far below any pixel
PIXEL_IOU_SUPERSAMPLE = 4  # sub-pixel grid of the mask IoU; 1 reproduces GR-ConvNet's masks


def normalize_angle(theta: float) -> float:
    """Wrap an angle (radians) into ``[-pi/2, pi/2)``, the period of a parallel-jaw grasp."""
    return (theta + HALF_TURN / 2) % HALF_TURN - HALF_TURN / 2


def angle_difference(a: float, b: float) -> float:
    """Smallest absolute difference between two grasp angles, modulo pi, in ``[0, pi/2]``.

    89 deg and -89 deg differ by 2 deg; 20 deg and -25 deg by 45 deg. (CROG's check
    ``|a-b| > 30 and |a+b| > 30`` wrongly accepts a ~ -b; this does not.)
    """
    d = abs(normalize_angle(a - b))
    return min(d, HALF_TURN - d)


@dataclass(frozen=True)
class Grasp:
    """A planar grasp rectangle: centre (x, y), closing-axis angle, opening width, jaw height.

    All lengths in pixels of the image it refers to; ``score`` is optional model confidence.
    """

    x: float
    y: float
    theta: float
    width: float
    height: float
    score: float | None = None

    def __post_init__(self) -> None:
        for name in ("x", "y", "theta", "width", "height"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"Grasp.{name} must be finite, got {value!r}")
        if self.width < 0 or self.height < 0:
            raise ValueError(f"Grasp width and height must be >= 0, got {self.width}, {self.height}")
        object.__setattr__(self, "theta", normalize_angle(float(self.theta)))

    # ---- geometry -------------------------------------------------------------------------
    @property
    def axis(self) -> np.ndarray:
        """Unit pixel vector of the closing axis (see module docstring for the sign)."""
        return np.array([math.cos(self.theta), -math.sin(self.theta)])

    @property
    def corners(self) -> np.ndarray:
        """The 4 corners as a (4, 2) array of (x, y), in Cornell order.

        Corner 0 -> 1 runs along the closing axis (length ``width``), 1 -> 2 across it
        (length ``height``); the polygon is closed by 2 -> 3 -> 0.
        """
        a = self.axis * (self.width / 2)
        n = np.array([-self.axis[1], self.axis[0]]) * (self.height / 2)
        c = np.array([self.x, self.y])
        return np.stack([c - a - n, c + a - n, c + a + n, c - a + n])

    @property
    def area(self) -> float:
        return self.width * self.height

    def polygon(self):
        from shapely.geometry import Polygon

        return Polygon(self.corners)

    def iou(self, other: "Grasp") -> float:
        """Exact Jaccard index of the two rotated rectangles (shapely).

        The overlay runs on a fine snapping grid: GEOS's floating-point overlay can return an empty
        intersection for two nearly identical thin rectangles. The union is taken as
        area(a) + area(b) - intersection, which cannot exceed its parts.
        """
        import shapely

        # Areas taken on the same snapped polygons, so identical rectangles score exactly 1.
        p = shapely.set_precision(self.polygon(), IOU_GRID_PX)
        q = shapely.set_precision(other.polygon(), IOU_GRID_PX)
        inter = shapely.intersection(p, q, grid_size=IOU_GRID_PX).area
        union = p.area + q.area - inter
        return float(min(max(inter / union, 0.0), 1.0)) if union > 0 else 0.0

    def mask(self, shape: tuple[int, int], supersample: int = 1) -> np.ndarray:
        """Boolean pixel mask of the rectangle, clipped to an image of ``shape`` = (H, W).

        Pixels are counted when their centre lies inside the rectangle (GR-ConvNet's rasterisation).
        Unlike their ``polygon`` helper, corners off the image are clipped, never wrapped around.
        ``supersample`` = k samples a grid k times finer and returns shape (k*H, k*W).
        """
        h, w = shape
        return self._raster((0, 0, w, h), supersample)

    def _raster(self, box: tuple[int, int, int, int], k: int) -> np.ndarray:
        """Sub-pixel-centre samples of the rectangle over the pixel box (x0, y0, x1, y1)."""
        x0, y0, x1, y1 = box
        xs = x0 + (np.arange((x1 - x0) * k) + 0.5) / k - self.x
        ys = y0 + (np.arange((y1 - y0) * k) + 0.5) / k - self.y
        ax, ay = self.axis
        along = np.abs(xs[None, :] * ax + ys[:, None] * ay)
        across = np.abs(-xs[None, :] * ay + ys[:, None] * ax)
        return (along <= self.width / 2) & (across <= self.height / 2)

    def pixel_iou(self, other: "Grasp", shape: tuple[int, int],
                  supersample: int = PIXEL_IOU_SUPERSAMPLE) -> float:
        """Jaccard index of the two rasterised masks on an image of ``shape`` (GR-ConvNet style).

        Only the parts inside the image count. ``supersample=1`` is GR-ConvNet's rasterisation; at
        1x two 20-px squares 1.25 px apart already differ from the exact IoU by 0.05, so by
        default each pixel is sampled on a 4 x 4 grid, which keeps the two within about
        perimeter / (4 x area): 0.05 for 20-px squares (0.025 seen), 0.0125 for 80-px ones.
        """
        h, w = shape
        pts = np.vstack([self.corners, other.corners])
        x0, y0 = np.maximum(np.floor(pts.min(axis=0)).astype(int), 0)
        x1, y1 = np.minimum(np.ceil(pts.max(axis=0)).astype(int) + 1, [w, h])
        if x0 >= x1 or y0 >= y1:
            return 0.0
        a = self._raster((x0, y0, x1, y1), supersample)
        b = other._raster((x0, y0, x1, y1), supersample)
        union = np.logical_or(a, b).sum()
        return float(np.logical_and(a, b).sum() / union) if union else 0.0

    # ---- transforms -----------------------------------------------------------------------
    def scaled(self, sx: float, sy: float | None = None) -> "Grasp":
        """The same grasp in an image resized by (sx, sy). Anisotropic scales change the angle."""
        sy = sx if sy is None else sy
        if math.isclose(sx, sy):
            return replace(self, x=self.x * sx, y=self.y * sy, width=self.width * sx, height=self.height * sx)
        corners = self.corners * np.array([sx, sy])
        return Grasp.from_corners(corners, score=self.score)

    def translated(self, dx: float, dy: float) -> "Grasp":
        return replace(self, x=self.x + dx, y=self.y + dy)

    def with_score(self, score: float | None) -> "Grasp":
        return replace(self, score=score)

    # ---- interchange formats --------------------------------------------------------------
    @classmethod
    def from_corners(cls, corners: Sequence[Sequence[float]], score: float | None = None) -> "Grasp":
        """From 4 (x, y) corners in Cornell order (0 -> 1 along the closing axis)."""
        pts = np.asarray(corners, dtype=float)
        if pts.shape != (4, 2):
            raise ValueError(f"a grasp rectangle needs 4 (x, y) corners, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("grasp corners contain NaN or infinite values")
        centre = pts.mean(axis=0)
        d = pts[1] - pts[0]
        width = float(np.hypot(*d))
        height = float(np.hypot(*(pts[2] - pts[1])))
        theta = math.atan2(-d[1], d[0])  # minus: y points down, theta is CCW on screen
        return cls(float(centre[0]), float(centre[1]), theta, width, height, score)

    def to_jacquard(self) -> str:
        """One line of Jacquard's ``x;y;theta_deg;w;h`` (theta clockwise on screen)."""
        return f"{self.x:.6g};{self.y:.6g};{-math.degrees(self.theta):.6g};{self.width:.6g};{self.height:.6g}"

    @classmethod
    def from_jacquard(cls, line: str) -> "Grasp":
        parts = line.strip().split(";")
        if len(parts) != 5:
            raise ValueError(f"expected 5 ';'-separated fields x;y;theta_deg;w;h, got {len(parts)}")
        x, y, theta_deg, w, h = (float(p) for p in parts)
        return cls(x, y, math.radians(-theta_deg), w, h)

    def to_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.theta, self.width, self.height], dtype=np.float64)

    @classmethod
    def from_array(cls, row: Iterable[float]) -> "Grasp":
        x, y, theta, w, h = (float(v) for v in list(row)[:5])
        return cls(x, y, theta, w, h)

    def to_dict(self) -> dict:
        d = {"x": self.x, "y": self.y, "theta": self.theta, "width": self.width, "height": self.height}
        if self.score is not None:
            d["score"] = self.score
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Grasp":
        try:
            return cls(float(d["x"]), float(d["y"]), float(d["theta"]), float(d["width"]), float(d["height"]),
                       None if d.get("score") is None else float(d["score"]))
        except KeyError as exc:
            raise ValueError(f"grasp is missing the key {exc.args[0]!r}") from None
