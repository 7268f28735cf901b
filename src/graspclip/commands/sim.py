"""`graspclip sim`: Run simulated robot grasping trials (Perception / Planning / Action)."""

from ..cli import NotYetImplemented

NAME = "sim"
HELP = "Run simulated robot grasping trials (Perception / Planning / Action)."


def configure(parser) -> None:
    pass


def run(args) -> int:
    raise NotYetImplemented("`graspclip sim` is not implemented yet (it arrives with the robot issue (#6)).")
