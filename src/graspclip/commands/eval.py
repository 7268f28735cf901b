"""`graspclip eval`: Evaluate a model on a dataset split with the grasp success metric.

    graspclip eval --model RUN/best --data DIR --split scene [--templates heldout] [--input-size PX] [--json]

Top-1 success (angle within 30 deg, Jaccard > 0.25 with some ground-truth grasp) and J@k, each
with a 95 % Wilson interval, and per kind / task / category. The test side unless ``--side train``
(or ``val``, where an imported split has one). On imported datasets (Cornell, Jacquard, OCID-VLG:
``--split image_wise`` ...) also the GR-ConvNet-comparable pixel-IoU success (docs/importing.md);
``--pixel-iou`` / ``--no-pixel-iou`` force it on or off.
"""

from __future__ import annotations

import argparse
import json

NAME = "eval"
HELP = "Evaluate a model on a dataset split with the grasp success metric."


def configure(parser: argparse.ArgumentParser) -> None:
    from ..data.splits import SPLITS
    from ..ontology import TEMPLATE_SETS
    from ..train.config import DEVICES

    parser.add_argument("--model", metavar="DIR", help="a saved model (e.g. RUN/best); default the shipped one")
    parser.add_argument("--data", metavar="DIR", help="dataset directory")
    parser.add_argument("--split", metavar="NAME", default="scene",
                        help=f"{', '.join(SPLITS)} (default scene), or an imported dataset's own (image_wise, ...)")
    parser.add_argument("--side", choices=("test", "val", "train"), default="test",
                        help="test (default); val where an imported split has one; train only to check fitting, "
                             "and the report says so")
    parser.add_argument("--pixel-iou", dest="pixel_iou", action=argparse.BooleanOptionalAction, default=None,
                        help="also report GR-ConvNet-comparable pixel-IoU success (default: on imported datasets)")
    parser.add_argument("--templates", choices=TEMPLATE_SETS, default=TEMPLATE_SETS[0],
                        help="instruction templates: those seen in training, or the held-out ones")
    parser.add_argument("--top-k", dest="top_k", type=int, default=5, help="k of J@k (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="fixes each sample's instruction (default 0)")
    parser.add_argument("--limit", type=int, help="evaluate N evenly spaced samples only")
    parser.add_argument("--batch-size", dest="batch_size", type=int, default=8)
    parser.add_argument("--cache", metavar="DIR", help="feature cache directory (default ~/.cache/graspclip/features)")
    parser.add_argument("--no-cache", dest="use_cache", action="store_false", help="do not cache encoder features")
    parser.add_argument("--device", choices=DEVICES, default=DEVICES[0])
    parser.add_argument("--input-size", dest="input_size", type=int, metavar="PX",
                        help="feed the model PX-pixel images instead of its own size (the network is unchanged; "
                             "maps and pixel lengths follow: ModelConfig.resized)")
    parser.add_argument("--second-look", dest="second_look", action="store_true",
                        help="rerank the top candidates by the model's second look at crops around them "
                             "(its second_look.json; `graspclip second-look` fits one)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")


def run(args: argparse.Namespace) -> int:
    from ..errors import GraspclipError
    from ..evaluate import evaluate
    from ..models import GraspCLIP
    from ..models.serialization import check_saved_model
    from ..train.cache import FeatureCache
    from ..train.ddp import pick_device

    if not args.data:
        raise GraspclipError("no dataset given (--data DIR)")
    if args.limit is not None and args.limit < 1:
        raise GraspclipError(f"--limit must be >= 1, got {args.limit}")
    check_saved_model(args.model)  # a bad model directory is named before the slow load
    model = GraspCLIP.from_pretrained(args.model).to(pick_device(args.device))
    if args.input_size is not None:
        model.set_training_options(input_size=args.input_size)  # a bad size is a GraspclipError naming it
    features = FeatureCache(model, args.cache) if args.use_cache else None
    if args.second_look:
        from ..evaluate import WithSecondLook
        from ..models.second_look import SecondLook

        model = WithSecondLook(model, SecondLook.from_pretrained(args.model))
    report = evaluate(model, args.data, args.split, side=args.side, templates=args.templates, top_k=args.top_k,
                      seed=args.seed, batch_size=args.batch_size, max_samples=args.limit, features=features,
                      progress=not args.json, pixel_iou=args.pixel_iou)
    print(json.dumps(report.to_dict(), indent=2) if args.json else report.format())
    return 0
