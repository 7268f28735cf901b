"""`graspclip eval`: Evaluate a model on a dataset split with the grasp success metric."""

from ..cli import NotYetImplemented

NAME = "eval"
HELP = "Evaluate a model on a dataset split with the grasp success metric."


def configure(parser) -> None:
    pass


def run(args) -> int:
    raise NotYetImplemented("`graspclip eval` is not implemented yet (it arrives with the model issue (#4)).")
