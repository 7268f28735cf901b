"""`graspclip annotate DIR [--port P]`: draw, adjust and task-label grasps in the browser."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "annotate"
HELP = "Draw, adjust and task-label the grasps of an imported dataset in the browser."


def configure(parser: argparse.ArgumentParser) -> None:
    from ..annotate.app import DEFAULT_HOST, DEFAULT_PORT

    parser.add_argument("dir", type=Path, help="an imported dataset (`graspclip data import`)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="default %(default)s")
    parser.add_argument("--host", default=DEFAULT_HOST,
                        help="interface to listen on (default %(default)s: this machine only; no authentication)")


def run(args) -> int:
    from ..annotate.app import serve

    serve(args.dir, host=args.host, port=args.port)
    return 0
