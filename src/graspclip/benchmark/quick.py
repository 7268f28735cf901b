"""``--quick``: a tiny dataset and a few steps, so every method runs end to end in a few minutes.

It checks that the whole benchmark runs (training, the head, every method's evaluation, the report,
the figures), not the numbers: with 12 tiny scenes and a handful of steps they mean nothing.
"""

from __future__ import annotations

from pathlib import Path

from .config import BenchmarkConfig
from .layout import Layout

QUICK_SCENES = 12  # enough for both sides of all four splits
QUICK_IMAGE_SIZE = 128  # pixels: rendering is cheap, objects still cover several /32 cells at 224 px
QUICK_SEED = 0
QUICK_WORKERS = 2
QUICK_STEPS = 4
QUICK_BATCH_SIZE = 4
QUICK_EVAL_LIMIT = 8
QUICK_QUALITATIVE = 4
QUICK_DEFAULTS = {"steps": QUICK_STEPS, "batch_size": QUICK_BATCH_SIZE, "eval_limit": QUICK_EVAL_LIMIT,
                  "qualitative": QUICK_QUALITATIVE}


def quick_dataset(out: str | Path, progress: bool = False) -> Path:
    """Generate (or reuse) the quick dataset in OUT/quick-data with graspclip.data's generator."""
    from ..data.generate import GenerateConfig, generate_dataset

    root = Layout(Path(out)).quick_data
    generate_dataset(root, GenerateConfig(n_scenes=QUICK_SCENES, seed=QUICK_SEED, image_size=QUICK_IMAGE_SIZE),
                     workers=QUICK_WORKERS, progress=progress)
    return root


def quick_config(out: str | Path, **options) -> BenchmarkConfig:
    """The quick dataset (generated if missing) with the quick defaults, ``options`` overriding them."""
    return BenchmarkConfig(**{"data": str(quick_dataset(out)), "out": str(out), **QUICK_DEFAULTS, **options})
