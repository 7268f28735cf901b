"""Validation curves of training runs as one picture: success and wrong-object share against samples seen.

    .venv/bin/python benchmarks/plot_curves.py --out docs/training_curves.png \
        control=training/runs/control csl+target=training/runs/csl-target [--zoom]

Each NAME=RUN reads RUN/metrics.csv (the val_* rows the trainer writes) and RUN/config.json (batch
size); samples seen = step x batch size from the run's own start, plus N with NAME=RUN+N (a run
fine-tuned from another run: N = the samples that one saw). Drawn with Pillow, as the benchmark's
chart is.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

SIZE = (900, 420)
MARGIN = (70, 30, 20, 50)  # left, top, right, bottom
COLOURS = [(200, 40, 40), (40, 90, 200), (30, 150, 70), (170, 90, 20), (120, 50, 160), (60, 60, 60)]
PANELS = (("val_success", "validation top-1 success %"), ("val_wrong_object", "top-1 on a wrong object %"))


def read_run(path: Path, offset: int = 0) -> list[dict]:
    batch = json.loads((path / "config.json").read_text())["batch_size"]
    rows = list(csv.DictReader(open(path / "metrics.csv", newline="")))
    return [{"samples": offset + int(r["step"]) * batch, **{k: float(r[k]) * 100 for k, _ in PANELS if r.get(k)}}
            for r in rows if r.get("val_success")]


def axis_range(values: list[float], zoom: bool = False) -> tuple[float, float]:
    """A panel's y range in percent: from 0 (so shares read as shares), or with ``zoom`` from just
    under the data (runs that differ by a point or two stay apart)."""
    if not values:
        return 0.0, 100.0
    if zoom:
        return max(0.0, min(values) - 2.0), min(100.0, max(values) + 2.0)
    return min(values + [0.0]), min(100.0, max(values + [1.0]) + 5)


def draw(runs: dict[str, list[dict]], zoom: bool = False) -> Image.Image:
    img = Image.new("RGB", SIZE, "white")
    d, font = ImageDraw.Draw(img), ImageFont.load_default()
    width = (SIZE[0] - MARGIN[0] - MARGIN[2]) // len(PANELS)
    xmax = max((p["samples"] for pts in runs.values() for p in pts), default=1) or 1
    for i, (key, title) in enumerate(PANELS):
        x0, y0 = MARGIN[0] + i * width, MARGIN[1]
        x1, y1 = x0 + width - 40, SIZE[1] - MARGIN[3]
        values = [p[key] for pts in runs.values() for p in pts if key in p]
        lo, hi = axis_range(values, zoom)
        to_xy = lambda s, v: (x0 + (x1 - x0) * s / xmax, y1 - (y1 - y0) * (v - lo) / max(hi - lo, 1e-9))
        d.rectangle([x0, y0, x1, y1], outline=(0, 0, 0))
        d.text((x0, y0 - 20), title, fill=(0, 0, 0), font=font)
        for frac in (0.0, 0.5, 1.0):
            v = lo + frac * (hi - lo)
            d.text((x0 - 40, to_xy(0, v)[1] - 6), f"{v:.1f}" if zoom else f"{v:.0f}", fill=(0, 0, 0), font=font)
            d.text((to_xy(frac * xmax, lo)[0] - 20, y1 + 6), f"{frac * xmax / 1000:.0f}k", fill=(0, 0, 0), font=font)
        d.text(((x0 + x1) // 2 - 40, y1 + 24), "samples seen", fill=(0, 0, 0), font=font)
        for j, (name, pts) in enumerate(runs.items()):
            colour = COLOURS[j % len(COLOURS)]
            xy = [to_xy(p["samples"], p[key]) for p in pts if key in p]
            if len(xy) > 1:
                d.line(xy, fill=colour, width=2)
            for x, y in xy:
                d.ellipse([x - 3, y - 3, x + 3, y + 3], fill=colour)
            if i == 0:
                d.text((x0 + 8, y0 + 8 + 14 * j), name, fill=colour, font=font)
    return img


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", metavar="NAME=RUN")
    p.add_argument("--out", required=True)
    p.add_argument("--zoom", action="store_true", help="y axes span the data rather than start at 0")
    args = p.parse_args(argv)
    runs = {}
    for spec in args.runs:
        name, _, path = spec.partition("=")
        path, _, offset = (path or name).partition("+")
        runs[name] = read_run(Path(path), int(offset or 0))
    draw(runs, args.zoom).save(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
