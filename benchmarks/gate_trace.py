"""Train as `graspclip train` does, and record FAG's gates and weight size as the run goes.

    python benchmarks/gate_trace.py --every 50 -- --data data/main --split scene --out RUN --steps 800 ...

Everything after ``--`` is `graspclip train`'s options. Every ``--every`` steps one row goes to
RUN/gates.csv: step, each FAG block's three gates (alpha of self-attention, cross-attention, FFN)
and its largest weight apart from the gates and the output biases (``benchmarks/fag_gates.py``). A
resumed run appends. docs/training.md, Study 22, reads these files.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from fag_gates import fag_blocks

GATES_FILE = "gates.csv"


def main() -> None:
    argv = sys.argv[1:]
    split = argv.index("--") if "--" in argv else len(argv)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=50, help="steps between rows")
    args = parser.parse_args(argv[:split])

    from graspclip.commands.train import build_config, configure
    from graspclip.train import Trainer
    from graspclip.train.build import build_model
    from graspclip.train.rng import seed_everything

    train_parser = argparse.ArgumentParser(prog="graspclip train")
    configure(train_parser)
    config = build_config(train_parser.parse_args(argv[split + 1:]))
    path = Path(config.out) / GATES_FILE

    seed_everything(config.seed)  # as the Trainer does before it builds a model: the same initial weights
    model = build_model(config.resolved())

    def record(trainer, step: int) -> None:
        if step % args.every:
            return
        blocks = fag_blocks(model)
        row = [step]
        for block in blocks.values():
            g = block.gates()
            row += [g["sa"], g["ca"], g["ffn"], block.largest_weight()]
        new = not path.is_file()
        with path.open("a", newline="") as f:
            out = csv.writer(f)
            if new:
                out.writerow(["step"] + [f"{name}.{col}" for name in blocks
                                         for col in ("alpha_sa", "alpha_ca", "alpha_ffn", "max_weight")])
            out.writerow(row)

    result = Trainer(config, model=model, progress=False, on_step=record).run()
    print(f"trained to step {result.step}/{result.total_steps} in {result.run_dir}; gates in {path}")


if __name__ == "__main__":
    main()
