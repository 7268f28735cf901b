"""The benchmark's bar chart, drawn with Pillow: per split a bar per method (top-1 success with its 95 %
interval) and the paper's number as a black tick on the bar. Pillow, not matplotlib: it is already a
dependency, and matplotlib is not one of graspclip's."""

from __future__ import annotations

from typing import Sequence

from PIL import Image, ImageDraw, ImageFont

from ..baselines.registry import METHODS
from .paper import PaperNumbers

BAR_WIDTH, GROUP_GAP = 14, 28  # pixels
PLOT_HEIGHT = 300
MARGIN_LEFT, MARGIN_TOP, MARGIN_BOTTOM, LEGEND_WIDTH = 56, 40, 40, 190
GRID_STEP = 20  # percent between grid lines
FONT_SIZE = 13
BACKGROUND, INK, GRID = (255, 255, 255), (20, 20, 20), (225, 225, 225)
PAPER_TICK = 3  # extra width of the paper's tick on each side of its bar
# One colour per method, in registry order (colour-blind-safe Tableau-like palette).
PALETTE = [(214, 39, 40), (127, 127, 127), (188, 189, 34), (44, 160, 44), (31, 119, 180), (255, 127, 14),
           (148, 103, 189), (140, 86, 75), (23, 190, 207)]


def load_font():
    try:
        return ImageFont.load_default(size=FONT_SIZE)
    except TypeError:  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


def draw_chart(results: Sequence, splits: Sequence[str], paper: PaperNumbers) -> Image.Image:
    """``results``: Result rows of one template set (method, split, success, ci_low, ci_high in %)."""
    methods = [m for m in METHODS if any(r.method == m for r in results)] or list(METHODS)[:1]
    colour = {m: PALETTE[i % len(PALETTE)] for i, m in enumerate(METHODS)}
    group = len(methods) * BAR_WIDTH + GROUP_GAP
    width = MARGIN_LEFT + len(splits) * group + LEGEND_WIDTH
    height = MARGIN_TOP + PLOT_HEIGHT + MARGIN_BOTTOM
    image = Image.new("RGB", (width, height), BACKGROUND)
    draw, font = ImageDraw.Draw(image), load_font()

    def y_of(percent: float) -> float:
        return MARGIN_TOP + PLOT_HEIGHT * (1 - percent / 100.0)

    draw.text((MARGIN_LEFT, 8), "top-1 success (%), ours with 95 % interval; black tick: the paper", fill=INK,
              font=font)
    for p in range(0, 101, GRID_STEP):
        draw.line([(MARGIN_LEFT, y_of(p)), (MARGIN_LEFT + len(splits) * group, y_of(p))], fill=GRID)
        draw.text((8, y_of(p) - FONT_SIZE // 2), f"{p:>3}", fill=INK, font=font)
    by_key = {(r.method, r.split): r for r in results}
    for g, split in enumerate(splits):
        x0 = MARGIN_LEFT + g * group + GROUP_GAP // 2
        draw.text((x0, MARGIN_TOP + PLOT_HEIGHT + 8), split, fill=INK, font=font)
        for k, method in enumerate(methods):
            left, right = x0 + k * BAR_WIDTH, x0 + (k + 1) * BAR_WIDTH - 2
            centre = (left + right) / 2
            r = by_key.get((method, split))
            if r is not None and r.success is not None:
                draw.rectangle([left, y_of(r.success), right, y_of(0)], fill=colour[method])
                draw.line([(centre, y_of(r.ci_low)), (centre, y_of(r.ci_high))], fill=INK, width=1)
            number = paper.number(method, split)
            if number is not None:
                draw.line([(left - PAPER_TICK, y_of(number)), (right + PAPER_TICK, y_of(number))], fill=INK, width=2)
    lx = MARGIN_LEFT + len(splits) * group + 12
    for k, method in enumerate(methods):
        y = MARGIN_TOP + k * (FONT_SIZE + 8)
        draw.rectangle([lx, y, lx + 12, y + 12], fill=colour[method])
        draw.text((lx + 18, y - 1), method, fill=INK, font=font)
    return image
