"""Shared by the dataset tests: one small real dataset, generated once per test session.

It lives at a fixed place under pytest's session base temp directory, so test modules that ask
for it share the files (a fixture imported into several modules would run once per module).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

# Tiny images keep rendering cheap; 10 scenes are enough for both sides of all four splits.
REF_SCENES, REF_SEED, REF_SIZE = 10, 5, 64


def reference_config():
    from graspclip.data.generate import GenerateConfig

    return GenerateConfig(n_scenes=REF_SCENES, seed=REF_SEED, image_size=REF_SIZE)


def reference_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The reference dataset (2 workers), generated on first use."""
    from graspclip.data.format import MANIFEST, read_json
    from graspclip.data.generate import generate_dataset

    root = tmp_path_factory.getbasetemp() / "graspclip-reference-dataset"
    manifest = root / MANIFEST
    if not (manifest.exists() and read_json(manifest).get("complete")):
        generate_dataset(root, reference_config(), workers=2, progress=False)
    return root


def file_hashes(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_helpers_reference_dataset_is_complete(tmp_path_factory):
    from graspclip.data.format import read_manifest

    assert read_manifest(reference_dataset(tmp_path_factory))["complete"] is True
