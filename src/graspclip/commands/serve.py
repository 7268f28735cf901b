"""`graspclip serve`: Serve grasp predictions over HTTP with a web page to try them."""

from ..cli import NotYetImplemented

NAME = "serve"
HELP = "Serve grasp predictions over HTTP with a web page to try them."


def configure(parser) -> None:
    pass


def run(args) -> int:
    raise NotYetImplemented("`graspclip serve` is not implemented yet (it arrives with the serving issue (#7)).")
