"""`graspclip data`: Generate, inspect and convert task-oriented grasp datasets."""

from ..cli import NotYetImplemented

NAME = "data"
HELP = "Generate, inspect and convert task-oriented grasp datasets."


def configure(parser) -> None:
    pass


def run(args) -> int:
    raise NotYetImplemented("`graspclip data` is not implemented yet (it arrives with the dataset issue (#3) and the import issue (#8)).")
