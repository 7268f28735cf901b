"""One module per `graspclip` sub-command: NAME, HELP, configure(parser), run(args); `data`'s
import / export / label actions are in :mod:`.data_io`.

Handlers import the library lazily so that `graspclip --help` does not load torch.
"""

COMMAND_MODULES = ("data", "train", "eval", "predict", "second_look", "benchmark", "sim", "serve", "annotate",
                   "export")


def check_output_file(path, option: str = "--out") -> None:
    """Refuse an output file that cannot be written, before any slow work (loading a model).

    The write itself still reports its own failure (a disk that fills up meanwhile); this catches
    the usual mistakes at once: a folder given as the file, a missing or read-only folder.
    """
    import os
    from pathlib import Path

    from ..errors import GraspclipError

    p = Path(path)
    if p.is_dir():
        raise GraspclipError(f"{option} {p}: is a folder; give the name of the file to write, e.g. {p / 'overlay.png'}")
    folder = p.parent
    if not folder.is_dir():
        raise GraspclipError(f"{option} {p}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):  # access() also says EROFS for a read-only file system
        raise GraspclipError(f"{option} {p}: cannot write in {folder} (read-only or no permission)")
