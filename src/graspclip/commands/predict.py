"""`graspclip predict`: task-oriented grasps for an image and an instruction."""

from __future__ import annotations

import dataclasses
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
    parser.add_argument("--second-look", dest="second_look", action="store_true",
                        help="rerank the top candidates by the model's second look at crops around them "
                             "(its second_look.json, from `graspclip second-look`; slower)")
    parser.add_argument("--onnx", default=None, metavar="DIR",
                        help="run an ONNX export (`graspclip export`) with ONNX Runtime instead of PyTorch")


def heatmap_for_overlay(transform, quality):
    """The quality map over the original image, at no more than the map's own resolution.

    The map holds no finer detail than its m x m pixels; the overlay enlarges it in 8 bits, where
    a float map at the image's size is 256 MiB for an 8192 x 8192 image.
    """
    h, w = transform.original_size
    scale = min(1.0, quality.shape[0] / max(h, w))
    small = dataclasses.replace(transform, original_size=(max(1, round(h * scale)), max(1, round(w * scale))))
    return small.map_to_original(quality)


def run(args) -> int:
    from ..errors import GraspclipError
    from ..images import MIN_IMAGE_SIDE, load_image
    from ..inference import grasps_json, is_blank, to_rgb_uint8
    from ..reranking import predict_with
    from . import check_output_file

    # Everything the command line names is checked before the model loads (seconds).
    if is_blank(args.instruction):
        raise GraspclipError("--instruction is empty; say what to grasp, e.g. 'pick up the mug'")
    if args.top_k < 1:
        raise GraspclipError(f"--top-k must be >= 1, got {args.top_k}")
    if args.onnx and args.model:
        raise GraspclipError("give --model or --onnx, not both")
    if args.out:
        check_output_file(args.out)
    image = load_image(args.image, min_side=MIN_IMAGE_SIDE)
    look = None
    if args.onnx:  # the same encode_image / predict interface, without torch
        from ..onnx.runtime import OnnxGraspModel

        model = OnnxGraspModel.load(args.onnx)
        if args.second_look:
            from ..onnx.runtime import OnnxSecondLook

            look = OnnxSecondLook.load(args.onnx)
    else:
        from ..models.graspclip import GraspCLIP
        from ..models.serialization import check_saved_model

        check_saved_model(args.model)
        model = GraspCLIP.from_pretrained(args.model)
        if args.second_look:
            from ..models.second_look import SecondLook

            look = SecondLook.from_pretrained(args.model)
    encoding = model.encode_image(image)
    grasps, maps = predict_with(model, look, image, args.instruction, args.top_k, encoding=encoding, return_maps=True)
    if len(grasps) < args.top_k:  # the map has fewer distinct peaks than asked for
        print(f"graspclip: note: found {len(grasps)} grasp(s) (distinct peaks of the quality map), fewer than "
              f"--top-k {args.top_k}", file=sys.stderr)
    if args.out:
        from ..viz import save_png
        from ..viz import overlay

        heat = heatmap_for_overlay(encoding.transform, maps["quality"])
        save_png(overlay(to_rgb_uint8(image), grasps, heat), args.out)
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
