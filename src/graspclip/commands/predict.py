"""`graspclip predict`: Predict task-oriented grasps for an image and an instruction."""

from ..cli import NotYetImplemented

NAME = "predict"
HELP = "Predict task-oriented grasps for an image and an instruction."


def configure(parser) -> None:
    pass


def run(args) -> int:
    raise NotYetImplemented("`graspclip predict` is not implemented yet (it arrives with the model issue (#4)).")
