"""Is a model's FAG alive? Its gates, the size of its weights, and what it adds to the map.

    python benchmarks/fag_gates.py src/graspclip/assets/model training/*/best

One row per model: the three gates (alpha of self-attention, cross-attention, FFN), the largest
weight of the block apart from the gates and the output biases, whether prediction runs it as a
constant shift (``AffordanceAttention.gated_off_shift``), and, on one 320-px scene image of a
dataset (``--data``, default data/val), how far the block moves the map: max |FAG(x) - x| over
max |x|. docs/training.md, Study 22, reads this table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from graspclip.models.fusion import AffordanceAttention

INSTRUCTION = "use the mug to pour water"


def fag_blocks(model) -> dict[str, AffordanceAttention]:
    return {name: m for name, m in model.fusion.named_modules() if isinstance(m, AffordanceAttention)}


def first_image(data: Path):
    import numpy as np
    from PIL import Image

    path = next(iter(sorted(data.glob("**/rgb*.png")) or sorted(data.glob("**/*.png"))), None)
    if path is None:
        return np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    return np.asarray(Image.open(path).convert("RGB"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="+", help="save_pretrained directories")
    parser.add_argument("--data", default="data/val", help="a dataset whose first image is fed (else noise)")
    args = parser.parse_args()
    torch.set_num_threads(1)

    from graspclip.models import GraspCLIP

    image = first_image(Path(args.data))
    print(f"{'model':44s} {'block':22s} {'alpha sa':>10s} {'alpha ca':>10s} {'alpha ffn':>10s} "
          f"{'max |w|':>9s} {'shift':>6s} {'moves map':>10s}")
    for directory in args.models:
        model = GraspCLIP.from_pretrained(directory)
        with torch.inference_mode():
            encoding = model.encode_image(image)
            text = model.encode_text([INSTRUCTION])
            inputs = {}  # each block's input, caught on the way through
            hooks = [b.register_forward_hook(lambda m, a, out, name=n: inputs.__setitem__(name, a[0]))
                     for n, b in fag_blocks(model).items()]
            model.forward_features(encoding.visual, text, high_tuned=model.high_stage is not None)
            for h in hooks:
                h.remove()
            for name, block in fag_blocks(model).items():
                x = inputs[name]
                block.train()  # the full computation, never the constant short cut
                moved = float((block(x, text) - x).abs().max() / x.abs().max().clamp(min=1e-12))
                block.eval()
                g = block.gates()
                print(f"{directory[-44:]:44s} {name:22s} {g['sa']:10.2e} {g['ca']:10.2e} {g['ffn']:10.2e} "
                      f"{block.largest_weight():9.1e} {'yes' if block.gated_off_shift() is not None else 'no':>6s} "
                      f"{moved:10.1e}")


if __name__ == "__main__":
    main()
