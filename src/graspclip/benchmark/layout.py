"""Where the benchmark keeps everything under OUT/, and reading a stored evaluation.

    OUT/runs/<network>/<split>/         one training run each (graspclip.train's layout; final/ is the model)
    OUT/runs/similarity/<split>/        the contrastive image-text head (offline / random encoders)
    OUT/evals/<method>__<split>__<templates>.json   one finished evaluation each
    OUT/perception.md, perception.csv, perception_heldout.csv, perception.png, qualitative.png
    OUT/provenance.json                 every invocation's command, the git commit, the dataset's hash
    OUT/quick-data/                     the tiny dataset of --quick
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

from .defaults import SPLIT_LABELS

SIMILARITY_RUN = "similarity"
FINAL_DIR = "final"  # graspclip.train's model after the last step
TRAINING_INFO = "training.json"  # beside a saved model: its step


@dataclass(frozen=True)
class Layout:
    out: Path

    def run_dir(self, network: str, split: str) -> Path:
        return self.out / "runs" / network / SPLIT_LABELS[split]

    def model_dir(self, network: str, split: str) -> Path:
        return self.run_dir(network, split) / FINAL_DIR

    def head_dir(self, split: str) -> Path:
        return self.out / "runs" / SIMILARITY_RUN / SPLIT_LABELS[split]

    def eval_path(self, method: str, split: str, templates: str) -> Path:
        return self.out / "evals" / f"{method}__{SPLIT_LABELS[split]}__{templates}.json"

    @property
    def quick_data(self) -> Path:
        return self.out / "quick-data"

    @property
    def provenance(self) -> Path:
        return self.out / "provenance.json"

    def report(self, name: str) -> Path:
        return self.out / name


def save_png(image, path: Path) -> Path:
    """A PIL image as a PNG, written atomically."""
    from ..fileio import write_bytes_atomic

    buf = io.BytesIO()
    image.save(buf, format="PNG")
    write_bytes_atomic(path, buf.getvalue())
    return path


def read_json(path: Path) -> dict | None:
    """A stored JSON object, or None if it is absent or unreadable (then it is simply redone)."""
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return value if isinstance(value, dict) else None


def trained_step(model_dir: Path) -> int | None:
    """The step a saved final model was trained to, or None when there is none."""
    info = read_json(model_dir / TRAINING_INFO)
    return info.get("step") if info else None
