"""`graspclip second-look`: fit a model's second look at crops around its top candidates.

    graspclip second-look --model DIR --objects-data data/main --lists-data data/rerank [--top-k 3]

The crop classifier learns from ``--objects-data``'s objects, the instruction's wanted categories and
the two weights from the model's own top-K on ``--lists-data`` (use a dataset no decision reads).
Writes ``second_look.json`` and ``second_look.safetensors`` into the model's directory (``--out``
elsewhere); ``graspclip eval --second-look`` and ``graspclip predict --second-look`` use them.
"""

from __future__ import annotations

import argparse
import json

NAME = "second-look"
HELP = "Fit a model's second look: a category classifier on crops around its top candidates."


def configure(parser: argparse.ArgumentParser) -> None:
    default = "default: SecondLookConfig's, graspclip.models.second_look"  # that module loads torch: not for --help
    parser.add_argument("--model", metavar="DIR", required=True, help="the saved model whose candidates it reranks")
    parser.add_argument("--objects-data", dest="objects_data", metavar="DIR", nargs="+", required=True,
                        help="datasets whose objects train the crop classifier (their scene split's train side)")
    parser.add_argument("--lists-data", dest="lists_data", metavar="DIR", required=True,
                        help="dataset whose samples fit the wanted categories and the weights")
    parser.add_argument("--object-scenes", dest="object_scenes", type=int, help="evenly spaced scenes (default all)")
    parser.add_argument("--list-limit", dest="list_limit", type=int, default=4000, help="samples (default 4000)")
    parser.add_argument("--top-k", dest="top_k", type=int, help=f"candidates reranked ({default})")
    parser.add_argument("--crop-side", dest="crop_side", type=int, help=f"crop side in original pixels ({default})")
    parser.add_argument("--crop-input", dest="crop_input", type=int,
                        help=f"the crop's side as the encoder sees it ({default})")
    parser.add_argument("--out", metavar="DIR", help="where to write it (default: --model's directory)")
    parser.add_argument("--threads", type=int, help="torch CPU threads")


def run(args: argparse.Namespace) -> int:
    from ..data.reader import DatasetReader
    from ..errors import GraspclipError
    from ..models import GraspCLIP
    from ..models.second_look import SecondLookConfig
    from ..models.serialization import check_saved_model

    for name in ("top_k", "crop_side", "crop_input", "list_limit"):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            raise GraspclipError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.top_k is not None and args.top_k < 2:
        raise GraspclipError("--top-k must be >= 2: a second look reorders candidates")
    for data in (*args.objects_data, args.lists_data):
        DatasetReader(data)  # a missing or broken dataset is named before the model loads
    check_saved_model(args.model)
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    from ..train.second_look import fit_second_look

    model = GraspCLIP.from_pretrained(args.model)
    given = {k: getattr(args, k) for k in ("crop_side", "crop_input", "top_k") if getattr(args, k) is not None}
    config = SecondLookConfig(**given)
    look, report = fit_second_look(model, args.objects_data, args.lists_data, config, args.object_scenes,
                                   args.list_limit)
    out = look.save_pretrained(args.out or args.model)
    print(json.dumps(report))
    print(f"wrote {out}: the lists' top-1 {100 * report['lists_top1']:.1f} % -> "
          f"{100 * report['lists_top1_reranked']:.1f} % reranked (fitted on them: optimistic)")
    return 0
