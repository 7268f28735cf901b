"""Physical and visual materials: density, friction, rendering properties and colour palettes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class MaterialKind:
    """What a material is made of: one row of :data:`MATERIAL_KINDS`."""

    density: float  # kg/m^3 of the solid material
    friction: float  # sliding friction coefficient against the table / fingers
    specular: float
    shininess: float
    reflectance: float
    alpha: float  # glass is see-through
    palette: tuple[RGB, ...]


MATERIAL_KINDS: dict[str, MaterialKind] = {
    "wood": MaterialKind(700.0, 0.8, 0.1, 0.1, 0.0, 1.0, (
        (0.55, 0.36, 0.20), (0.71, 0.52, 0.32), (0.42, 0.26, 0.15), (0.80, 0.64, 0.44), (0.33, 0.20, 0.12))),
    "plastic": MaterialKind(1050.0, 0.7, 0.3, 0.5, 0.0, 1.0, (
        (0.80, 0.12, 0.12), (0.12, 0.32, 0.78), (0.15, 0.60, 0.25), (0.10, 0.10, 0.10), (0.93, 0.93, 0.90),
        (0.95, 0.75, 0.10), (0.95, 0.45, 0.10), (0.50, 0.20, 0.65), (0.10, 0.65, 0.70))),
    "metal": MaterialKind(7850.0, 0.6, 0.5, 0.6, 0.1, 1.0, (
        (0.75, 0.75, 0.77), (0.62, 0.63, 0.66), (0.45, 0.46, 0.49), (0.85, 0.85, 0.86), (0.30, 0.30, 0.32))),
    "ceramic": MaterialKind(2400.0, 0.7, 0.5, 0.7, 0.05, 1.0, (
        (0.95, 0.95, 0.93), (0.93, 0.88, 0.76), (0.25, 0.45, 0.70), (0.40, 0.62, 0.45), (0.75, 0.38, 0.25),
        (0.85, 0.30, 0.35), (0.20, 0.20, 0.22))),
    "glass": MaterialKind(2500.0, 0.6, 1.0, 1.0, 0.3, 0.6, (
        (0.80, 0.92, 0.95), (0.35, 0.60, 0.35), (0.55, 0.35, 0.15), (0.50, 0.70, 0.85))),
}

ALUMINIUM_DENSITY = 2700.0  # pans and pots are often aluminium, not steel
COLOUR_JITTER = 0.04  # per-instance variation around a palette colour


@dataclass(frozen=True)
class Material:
    """One material of one instance: kind plus its sampled colour (and optional overrides)."""

    kind: str
    rgb: RGB
    density_override: float | None = None
    texture: str | None = None  # a MuJoCo builtin 2d texture ("checker") drawn with rgb and a darker tone

    def __post_init__(self) -> None:
        if self.kind not in MATERIAL_KINDS:
            raise ValueError(f"unknown material kind {self.kind!r}; known: {sorted(MATERIAL_KINDS)}")

    @property
    def props(self) -> MaterialKind:
        return MATERIAL_KINDS[self.kind]

    @property
    def density(self) -> float:
        return self.props.density if self.density_override is None else self.density_override

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        return (*self.rgb, self.props.alpha)


def sample_material(rng: np.random.Generator, kind: str, rgb: RGB | None = None,
                    density: float | None = None, texture: str | None = None) -> Material:
    """A material of ``kind`` with a palette colour (jittered) unless ``rgb`` is given."""
    if kind not in MATERIAL_KINDS:
        raise ValueError(f"unknown material kind {kind!r}; known: {sorted(MATERIAL_KINDS)}")
    if rgb is None:
        palette = MATERIAL_KINDS[kind].palette
        base = np.asarray(palette[int(rng.integers(len(palette)))])
        rgb = tuple(float(c) for c in np.clip(base + rng.uniform(-COLOUR_JITTER, COLOUR_JITTER, 3), 0.0, 1.0))
    return Material(kind, tuple(rgb), density, texture)
