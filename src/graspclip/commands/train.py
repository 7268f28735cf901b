"""`graspclip train`: Train GraspCLIP (or a baseline) on a dataset split.

Options come from, in increasing priority: TrainConfig's defaults; ``--config FILE`` (JSON or
YAML) or else, when RUN already holds a run, RUN/config.json; the flags given. So the same command
again, or just ``graspclip train --out RUN``, resumes an interrupted run; a flag that contradicts
the run's config is refused. Distributed: ``torchrun --nproc_per_node N -m graspclip.train ...``.

Fine-tuning on an imported dataset (docs/importing.md), keeping the task-oriented skills by mixing
generated samples into every epoch::

    graspclip train --init src/graspclip/assets/model --data data/cornell --split image_wise \
        --mix-data data/main --mix-ratio 0.3 --out runs/cornell
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from . import key_value

NAME = "train"
HELP = "Train GraspCLIP (or a baseline) on a dataset split."
S = argparse.SUPPRESS  # flags not given stay out of the namespace, so they cannot override a config file


def configure(parser: argparse.ArgumentParser) -> None:
    from ..data.splits import SPLITS  # light: no torch

    generated = ", ".join(SPLITS)
    parser.add_argument("--config", metavar="FILE", help="training options as JSON or YAML (flags override it)")
    g = parser.add_argument_group("data and run")
    g.add_argument("--data", metavar="DIR", default=S,
                   help="dataset directory (graspclip data generate, or data import)")
    g.add_argument("--split", metavar="NAME", default=S,
                   help=f"split: {generated} (default scene), or an imported dataset's own (image_wise, ...)")
    g.add_argument("--mix-data", dest="mix_data", metavar="DIR", default=S,
                   help="a second (generated) dataset whose training samples are mixed into every epoch")
    g.add_argument("--mix-ratio", dest="mix_ratio", type=float, default=S, metavar="R",
                   help="share of each epoch's samples taken from --mix-data, in (0, 1)")
    g.add_argument("--mix-split", dest="mix_split", metavar="NAME", default=S,
                   help="the --mix-data split whose train side is mixed in (default scene)")
    g.add_argument("--out", metavar="RUN", default=S, help="run directory; an existing run is resumed")
    g.add_argument("--templates", choices=("train", "heldout"), default=S, help="instruction templates to train on")
    g.add_argument("--augment", action="store_true", default=S, help="flip / rotate / shift / colour jitter")
    m = parser.add_argument_group("model")
    m.add_argument("--preset", default=S, help="model size preset: cpu (default) or paper")
    m.add_argument("--encoder", default=S, help="frozen encoders: offline (default), clip-rn50, random")
    m.add_argument("--encoder-option", dest="encoder_options", type=key_value, action="append", default=S,
                   metavar="KEY=VALUE", help="encoder option, e.g. weights=openai (repeatable)")
    m.add_argument("--fusion", nargs="+", default=S, metavar="KIND",
                   help="grounding per stage, e.g. cog fag (default), cog cog, fag")
    m.add_argument("--init", metavar="MODEL", default=S, help="fine-tune a saved model directory")
    m.add_argument("--model-option", dest="model_options", type=key_value, action="append", default=S,
                   metavar="KEY=VALUE", help="loss option of the model, e.g. angle_label_sigma=2 or target_weight=1 "
                                             "(repeatable; docs/training.md)")
    o = parser.add_argument_group("optimisation")
    o.add_argument("--epochs", type=int, default=S, help="epochs (default 500, the paper's)")
    o.add_argument("--steps", type=int, default=S, help="optimizer steps in all (overrides --epochs)")
    o.add_argument("--batch-size", dest="batch_size", type=int, default=S, help="per process (default 1)")
    o.add_argument("--lr", type=float, default=S, help="Adam learning rate (default 1e-4)")
    o.add_argument("--lr-schedule", dest="lr_schedule", choices=("constant", "cosine"), default=S,
                   help="constant (default) or cosine decay to 0 over --schedule-steps")
    o.add_argument("--schedule-steps", dest="schedule_steps", type=int, default=S,
                   help="length of the cosine decay in steps (fixed when the run starts)")
    o.add_argument("--warmup-steps", dest="warmup_steps", type=int, default=S, help="linear warm-up (default 0)")
    o.add_argument("--weight-decay", dest="weight_decay", type=float, default=S, help="default 1e-4")
    o.add_argument("--seed", type=int, default=S)
    r = parser.add_argument_group("running")
    r.add_argument("--val-data", dest="val_data", metavar="DIR", default=S,
                   help="validate on this dataset's split test side (another seed) instead of --data's, "
                        "so RUN/best is never picked on the test side")
    r.add_argument("--eval-every", dest="eval_every", type=int, default=S,
                   help="validate every N steps and at the end (default 500; 0: only at the end)")
    r.add_argument("--no-eval", dest="validation", action="store_false", default=S,
                   help="no validation at all (no RUN/best)")
    r.add_argument("--eval-samples", dest="eval_samples", type=int, default=S,
                   help="validate on N evenly spaced test samples (default all)")
    r.add_argument("--log-every", dest="log_every", type=int, default=S, help="default 10 steps")
    r.add_argument("--checkpoint-every", dest="checkpoint_every", type=int, default=S, help="default 200 steps")
    r.add_argument("--num-workers", dest="num_workers", type=int, default=S, help="data loader processes")
    r.add_argument("--cache", metavar="DIR", default=S, help="feature cache (default ~/.cache/graspclip/features)")
    r.add_argument("--no-cache", dest="use_cache", action="store_false", default=S,
                   help="run the frozen encoders on every step")
    r.add_argument("--device", choices=("auto", "cpu", "cuda"), default=S)
    r.add_argument("--threads", type=int, default=S, help="torch threads per process (on shared cores, try 1)")
    r.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def build_config(args: argparse.Namespace):
    from ..train import TrainConfig
    from ..train.loop import CONFIG_FILE

    flags = {k: v for k, v in vars(args).items() if k in TrainConfig.__dataclass_fields__}
    for name in ("encoder_options", "model_options"):
        if name in flags:
            flags[name] = dict(flags[name])
    base = {}
    if args.config:
        base = TrainConfig.load(args.config).to_dict()
    elif "out" in flags and (Path(flags["out"]) / CONFIG_FILE).is_file():
        base = TrainConfig.load(Path(flags["out"]) / CONFIG_FILE).to_dict()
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
