"""Average the weights of runs fine-tuned from one init (a uniform model soup) into a new model directory.

    .venv/bin/python benchmarks/average_models.py --model training/study16-rank-mid/best \
        training/study17-seed-soup/best --out training/study17-seed-soup/soup

The configs must be equal; that the runs shared an init is the caller's to know (their config.json
files record it). Judge the soup as any candidate: `benchmarks/compare_models.py` on validation data.
"""

from __future__ import annotations

import argparse
import sys


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", nargs="+", required=True, help="save_pretrained directories (two or more)")
    parser.add_argument("--out", required=True, help="directory to write the averaged model into")
    args = parser.parse_args()
    from graspclip.errors import GraspclipError
    from graspclip.models.soup import average_models

    try:
        model = average_models(args.model)
    except GraspclipError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{model.save_pretrained(args.out)}: the mean of {len(args.model)} models")
    return 0


if __name__ == "__main__":
    sys.exit(main())
