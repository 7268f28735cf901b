"""`graspclip train`: Train GraspCLIP (or a baseline) on a dataset split."""

from ..cli import NotYetImplemented

NAME = "train"
HELP = "Train GraspCLIP (or a baseline) on a dataset split."


def configure(parser) -> None:
    pass


def run(args) -> int:
    raise NotYetImplemented("`graspclip train` is not implemented yet (it arrives with the model issue (#4)).")
