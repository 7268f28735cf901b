"""Writing the robot module's outputs (reports, GIFs, calibrations, label checks) to disk."""

from __future__ import annotations

import os
from pathlib import Path


def write_public(path: str | os.PathLike, data: bytes) -> Path:
    """Write atomically (:func:`graspclip.fileio.write_bytes_atomic`); the file gets the ordinary
    mode (0666 less the umask), so people can read these outputs."""
    from ..fileio import write_bytes_atomic

    return write_bytes_atomic(path, data)
