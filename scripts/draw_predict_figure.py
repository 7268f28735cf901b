"""Redraw docs/predict.png: the shipped model's top-3 grasps and quality heatmap on examples/kitchen.png
for two instructions side by side (best grasp in red).

    .venv/bin/python scripts/draw_predict_figure.py [--model DIR] [--out docs/predict.png]
"""

from __future__ import annotations

import argparse

from PIL import Image, ImageDraw, ImageFont

INSTRUCTIONS = ("use the knife to cut the apple", "hand me the knife")
TITLE_PX, GAP_PX = 24, 10


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", default=None)
    p.add_argument("--image", default="examples/kitchen.png")
    p.add_argument("--out", default="docs/predict.png")
    args = p.parse_args()

    import torch

    from graspclip.images import load_image
    from graspclip.models import GraspCLIP
    from graspclip.viz import overlay

    torch.set_num_threads(1)
    model = GraspCLIP.from_pretrained(args.model)
    image = load_image(args.image)
    encoding = model.encode_image(image)
    panels = []
    for text in INSTRUCTIONS:
        grasps, maps = model.predict(encoding, text, top_k=3, return_maps=True)
        region = encoding.transform.region  # the heatmap of the image itself, not of the letterbox padding
        x0, y0, w, h = (round(v * model.config.map_size / model.config.input_size) for v in region)
        panels.append((text, overlay(image, grasps, maps["quality"][y0:y0 + h, x0:x0 + w])))
    w, h = panels[0][1].size
    sheet = Image.new("RGB", (2 * w + GAP_PX, h + TITLE_PX), "white")
    draw, font = ImageDraw.Draw(sheet), ImageFont.load_default()
    for i, (text, panel) in enumerate(panels):
        sheet.paste(panel, (i * (w + GAP_PX), TITLE_PX))
        draw.text((i * (w + GAP_PX) + 4, 6), f'"{text}"', fill=(0, 0, 0), font=font)
    sheet.save(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
