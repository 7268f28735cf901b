"""`graspclip train`: Train GraspCLIP (or a baseline) on a dataset split.

Options come from, in increasing priority: TrainConfig's defaults; ``--config FILE`` (JSON or
YAML) or else, when RUN already holds a run, RUN/config.json; the flags given. So the same command
again, or just ``graspclip train --out RUN``, resumes an interrupted run; a flag that contradicts
the run's config is refused. Distributed: ``torchrun --nproc_per_node N -m graspclip train ...``.

Fine-tuning on an imported dataset (docs/importing.md), keeping the task-oriented skills by mixing
generated samples into every epoch::

    graspclip train --init src/graspclip/assets/model --data data/cornell --split image_wise \
        --mix-data data/main --mix-ratio 0.3 --out runs/cornell
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from .options import add_options, given_options

NAME = "train"
HELP = "Train GraspCLIP (or a baseline) on a dataset split."


def configure(parser: argparse.ArgumentParser) -> None:
    from ..train.config import TrainConfig  # light: no torch

    # Options not given stay out of the namespace (add_options), so they cannot override a config file.
    parser.add_argument("--config", metavar="FILE", help="training options as JSON or YAML (flags override it)")
    groups = add_options(parser, TrainConfig)
    groups["running"].add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def build_config(args: argparse.Namespace):
    from ..train.config import CONFIG_FILE, TrainConfig

    flags = given_options(args, TrainConfig)
    base = {}
    if args.config:
        base = TrainConfig.load(args.config).to_dict()
    elif "out" in flags and (Path(flags["out"]) / CONFIG_FILE).is_file():
        base = TrainConfig.load_run(Path(flags["out"]) / CONFIG_FILE).to_dict()
    return TrainConfig.from_dict({**base, **flags}, source="training options")


def run(args: argparse.Namespace) -> int:
    from ..train import Trainer

    result = Trainer(build_config(args), progress=args.progress).run()
    if os.environ.get("RANK", "0") == "0":  # under torchrun, one summary line, not one per process
        best = (f"best validation {100 * result.best_success:.2f}% at step {result.best_step}"
                if result.best_success is not None else "no validation")
        state = "stopped" if result.stopped else "trained"
        print(f"{state} to step {result.step}/{result.total_steps} in {result.run_dir} ({best})")
    return 0
