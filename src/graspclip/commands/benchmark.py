"""`graspclip benchmark`: Reproduce the paper's perception tables (baselines and ablations)."""

from ..cli import NotYetImplemented

NAME = "benchmark"
HELP = "Reproduce the paper's perception tables (baselines and ablations)."


def configure(parser) -> None:
    pass


def run(args) -> int:
    raise NotYetImplemented("`graspclip benchmark` is not implemented yet (it arrives with the benchmark issue (#5)).")
