"""Preview images: a scene's RGB with its ground-truth grasps drawn, one colour per part."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .scene import Scene

# Distinct colours, indexed by the part's id in the ontology (cycled if there are more parts).
PART_COLOURS = ((230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48),
                (145, 30, 180), (70, 240, 240), (240, 50, 230), (210, 245, 60), (250, 190, 212))
JAW_COLOUR = (20, 20, 20)
INVALID_COLOUR = (150, 150, 150)  # occluded or colliding grasps, when drawn
LEGEND_ROW_PX = 12


def part_colour(scene: Scene, part: str) -> tuple[int, int, int]:
    k = scene.part_names.index(part) if part in scene.part_names else len(PART_COLOURS) - 1
    return PART_COLOURS[k % len(PART_COLOURS)]


def draw_scene(scene: Scene, show_invalid: bool = False, scale: int = 2, legend: bool = True):
    """A PIL image of ``scene.rgb`` (upscaled by ``scale``) with the valid grasps of upright objects.

    Invalid grasps (not visible or colliding) are drawn thin and grey with ``show_invalid``.
    """
    from PIL import Image, ImageDraw

    if scene.rgb is None:
        raise ValueError("the scene has no RGB image (rebuilt from metadata only)")
    image = Image.fromarray(np.asarray(scene.rgb, np.uint8)).resize(
        (scene.rgb.shape[1] * scale, scene.rgb.shape[0] * scale), Image.NEAREST)
    used: dict[str, tuple[int, int, int]] = {}
    for obj in scene.objects:
        for pg in obj.grasps:
            g = pg.grasp.scaled(scale)
            if pg.valid:
                colour = used.setdefault(pg.part, part_colour(scene, pg.part))
                g.draw(image, color=colour, jaw_color=JAW_COLOUR, line_width=2)
            elif show_invalid:
                g.draw(image, color=INVALID_COLOUR, jaw_color=INVALID_COLOUR, line_width=1)
    if legend and used:
        draw = ImageDraw.Draw(image)
        for row, (part, colour) in enumerate(sorted(used.items())):
            y = 4 + row * LEGEND_ROW_PX
            draw.rectangle([4, y, 12, y + 8], fill=colour)
            draw.text((16, y - 2), part, fill=(255, 255, 255))
    return image


def save_preview(scene: Scene, path: str | Path, **kwargs) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    draw_scene(scene, **kwargs).save(path)
    return path
