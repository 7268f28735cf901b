"""What a run was trained from, by content: so a run moved to another machine (a fresh clone,
other absolute paths) resumes, while a different dataset or init model under the same path does not.

RUN/inputs.json maps each path option of the run (``data``, ``val_data``, ``mix_data``, ``init``, ``distill``)
to the sha256 of what identifies it: a dataset's manifest.json (which lists every file's sha256),
a model directory's config.json and model.safetensors.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..data.format import MANIFEST
from ..fileio import write_json_atomic

INPUTS_FILE = "inputs.json"
DATASET_FIELDS = ("data", "val_data", "mix_data")
MODEL_FIELDS = ("init", "distill")
MODEL_FILES = ("config.json", "model.safetensors")


def fingerprint(field: str, path: str | None) -> str | None:
    """The content hash of a run input, or None when it is not given or cannot be read."""
    if not path:
        return None
    names = MODEL_FILES if field in MODEL_FIELDS else (MANIFEST,)
    h = hashlib.sha256()
    try:
        for name in names:
            h.update(name.encode() + b"\0" + (Path(path) / name).read_bytes())
    except OSError:
        return None
    return h.hexdigest()


def fingerprints(config) -> dict[str, str | None]:
    return {f: fingerprint(f, getattr(config, f)) for f in DATASET_FIELDS + MODEL_FIELDS}


def write(run_dir: Path, config) -> None:
    write_json_atomic(run_dir / INPUTS_FILE, fingerprints(config))


def moved_fields(run_dir: Path, config, saved) -> set[str]:
    """Path options whose text differs from the saved run's but whose content is the same (the run
    was moved): these do not block a resume."""
    path = run_dir / INPUTS_FILE
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return set()
    now = fingerprints(config)
    return {f for f in DATASET_FIELDS + MODEL_FIELDS
            if getattr(config, f) != getattr(saved, f) and recorded.get(f) and recorded.get(f) == now[f]}


def changed_fields(run_dir: Path, config) -> list[str]:
    """Inputs whose content differs from what the run started from (a regenerated dataset, a
    retrained init model under the same path): resuming would mix two experiments."""
    try:
        recorded = json.loads((run_dir / INPUTS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    now = fingerprints(config)
    return [f"{f}: {getattr(config, f)} is not what the run started from (its content hash changed)"
            for f in DATASET_FIELDS + MODEL_FIELDS if recorded.get(f) and now[f] and recorded[f] != now[f]]
