"""Importers: public grasp datasets, as their authors distribute them, into graspclip's format.

    report = import_dataset("cornell", "downloads/cornell", "data/cornell", seed=0)
    print(report.summary(Path("data/cornell")))

Each importer parses one source (:mod:`.cornell`, :mod:`.jacquard`, :mod:`.ocid_vlg`); the shared
:mod:`.base` writes the dataset, :mod:`.store` reads and edits it. See docs/importing.md.
"""

from __future__ import annotations

import os
from typing import Callable

from ...errors import GraspclipError
from .base import Importer, ImportReport, run_import

FORMATS = ("cornell", "jacquard", "ocid-vlg")


def get_importer(name: str) -> Importer:
    if name == "cornell":
        from .cornell import CornellImporter

        return CornellImporter()
    if name == "jacquard":
        from .jacquard import JacquardImporter

        return JacquardImporter()
    if name == "ocid-vlg":
        from .ocid_vlg import OcidVlgImporter

        return OcidVlgImporter()
    raise GraspclipError(f"unknown dataset format {name!r}; choose one of {', '.join(FORMATS)}")


def import_dataset(name: str, src: str | os.PathLike, out: str | os.PathLike, seed: int = 0,
                   progress: Callable[[int], None] | None = None) -> ImportReport:
    """Import ``src`` (dataset ``name``) into a new graspclip dataset ``out``; nothing is left on failure."""
    return run_import(get_importer(name), src, out, seed=seed, progress=progress)


__all__ = ["FORMATS", "ImportReport", "Importer", "get_importer", "import_dataset"]
