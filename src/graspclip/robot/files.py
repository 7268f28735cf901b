"""Writing the robot module's outputs (reports, GIFs, calibrations, label checks) to disk."""

from __future__ import annotations

import os
from pathlib import Path

PUBLIC_MODE = 0o644


def write_public(path: str | os.PathLike, data: bytes) -> Path:
    """Write atomically, then make the file world-readable: the atomic writer's temporary file is
    created private (0600), and these files are for people to read."""
    from ..data.format import write_bytes_atomic

    write_bytes_atomic(path, data)
    os.chmod(path, PUBLIC_MODE)
    return Path(path)
