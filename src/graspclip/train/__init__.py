"""graspclip.train: the training loop, feature cache, checkpoints and DDP.

    from graspclip.train import TrainConfig, train
    result = train(TrainConfig(data="DATA", split="scene", out="RUN", steps=1000))

``graspclip train`` is the command-line face of the same; ``python -m graspclip.train`` too, which
is what ``torchrun`` launches for distributed training.
"""

from .build import build_model
from .cache import FeatureCache, default_cache_dir
from .checkpoint import TrainState
from .config import TrainConfig
from .loop import Trainer, TrainResult, train

__all__ = ["FeatureCache", "TrainConfig", "TrainResult", "TrainState", "Trainer", "build_model",
           "default_cache_dir", "train"]
