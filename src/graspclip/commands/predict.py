"""`graspclip predict`: task-oriented grasps for an image and an instruction."""

from __future__ import annotations

import json
import sys

NAME = "predict"
HELP = "Predict task-oriented grasps for an image and an instruction."


def configure(parser) -> None:
    parser.add_argument("--image", required=True, help="RGB image of the tabletop (PNG, JPEG, ...)")
    parser.add_argument("--instruction", required=True, help='e.g. "use the knife to cut the apple"')
    parser.add_argument("--model", default=None, help="model directory (default: the shipped model)")
    parser.add_argument("--top-k", type=int, default=1, help="number of ranked grasps (default 1)")
    parser.add_argument("--out", default=None, help="write the image with grasps and quality heatmap here (PNG)")
    parser.add_argument("--json", action="store_true", help="print the grasps as JSON on stdout")
    parser.add_argument("--onnx", default=None, metavar="DIR",
                        help="run an ONNX export (`graspclip export`) with ONNX Runtime instead of PyTorch")


def grasps_json(grasps) -> dict:
    """The documented output: {"grasps": [{x, y, theta, width, height, score}, ...]}, best first."""
    return {"grasps": [{"x": g.x, "y": g.y, "theta": g.theta, "width": g.width, "height": g.height,
                        "score": g.score} for g in grasps]}


def run(args) -> int:
    from ..errors import GraspclipError
    from ..images import load_image

    if args.top_k < 1:
        raise GraspclipError(f"--top-k must be >= 1, got {args.top_k}")
    if args.onnx and args.model:
        raise GraspclipError("give --model or --onnx, not both")
    image = load_image(args.image)
    if args.onnx:  # the same encode_image / predict interface, without torch
        from ..export.onnx_runtime import OnnxGraspModel

        model = OnnxGraspModel.load(args.onnx)
    else:
        from ..models.graspclip import GraspCLIP

        model = GraspCLIP.from_pretrained(args.model)
    encoding = model.encode_image(image)
    grasps, maps = model.predict(encoding, args.instruction, top_k=args.top_k, return_maps=True)
    if args.out:
        from ..images import save_png_atomic
        from ..models.preprocess import to_rgb_uint8
        from ..viz import overlay

        heat = encoding.transform.map_to_original(maps["quality"])
        save_png_atomic(overlay(to_rgb_uint8(image), grasps, heat), args.out)
    if args.json:
        json.dump(grasps_json(grasps), sys.stdout, indent=2)
        print()
    else:
        for rank, g in enumerate(grasps, 1):
            print(f"{rank}. x={g.x:.1f} y={g.y:.1f} theta={g.theta:+.3f} rad width={g.width:.1f} "
                  f"height={g.height:.1f} score={g.score:.3f}")
        if args.out:
            print(f"wrote {args.out}")
    return 0
