"""graspclip.data: the generated dataset's format, splits, generation driver and torch Dataset.

    generate_dataset("data/tools", GenerateConfig(n_scenes=2000, seed=0), workers=2)
    ds = GraspDataset("data/tools", split="instance", side="train", map_size=160, augment=Augment())
    for sample in iter_samples("data/tools", split="category", side="test"): ...

See docs/dataset.md for the on-disk format and the split rules. The torch parts are imported
lazily so that reading samples for evaluation does not load torch.
"""

from .augment import Augment, AugmentDraw
from .format import FORMAT_VERSION, GENERATOR_VERSION
from .generate import GenerateConfig, generate_dataset
from .reader import DatasetReader, Sample, iter_samples
from .splits import SIDES, SPLITS, Partition, check_leakage

__all__ = ["Augment", "AugmentDraw", "DatasetReader", "FORMAT_VERSION", "GENERATOR_VERSION", "GenerateConfig",
           "GraspDataset", "Partition", "SIDES", "SPLITS", "Sample", "check_leakage", "collate_grasp_batch",
           "generate_dataset", "iter_samples"]


def __getattr__(name: str):
    if name in ("GraspDataset", "collate_grasp_batch"):
        from . import dataset

        return getattr(dataset, name)
    raise AttributeError(f"module 'graspclip.data' has no attribute {name!r}")
