"""A uniform "model soup": the mean of the weights of models fine-tuned from one initialisation.

Runs that start from the same weights and differ only in their sample order tend to end in one basin
of the loss, where the mean of their weights predicts at least as well as either (Wortsman et al.,
2022). Nothing checks that the runs shared an init: averaging unrelated models gives nonsense, so
call this only on runs whose ``config.json`` records the same ``--init``. The configs must be equal
(``rank_weight`` and other training-only fields included: they describe how the weights were made).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import torch
from safetensors.torch import load_file

from ..errors import GraspclipError
from .config import ModelConfig
from .graspclip import CONFIG_NAME, WEIGHTS_NAME, GraspCLIP
from .serialization import check_saved_model


def average_models(directories: Sequence[str | Path]) -> GraspCLIP:
    """The model whose trainable weights are the mean of those saved in ``directories``."""
    if len(directories) < 2:
        raise GraspclipError(f"averaging needs at least two models, got {len(directories)}")
    first = GraspCLIP.from_pretrained(directories[0])  # checks its files and that they fit its config
    states = [first.trainable_state_dict()]
    for directory in directories[1:]:
        directory = check_saved_model(directory)
        if ModelConfig.from_json((directory / CONFIG_NAME).read_text(encoding="utf-8")).to_json() != first.config.to_json():
            raise GraspclipError(f"{directory} has another config than {directories[0]}; only runs of one "
                                 "recipe from one init can be averaged")
        states.append(load_file(str(directory / WEIGHTS_NAME)))  # same config: the same weight names
    if any(s.keys() != states[0].keys() for s in states):
        raise GraspclipError("the models' weight files hold different weights; save them again")
    mean = {}
    for name, tensor in states[0].items():
        if tensor.is_floating_point():
            mean[name] = torch.stack([s[name] for s in states]).mean(0)
        else:  # counters (e.g. BatchNorm's num_batches_tracked) are not weights
            mean[name] = tensor
    first.load_state_dict(mean, strict=False)  # the frozen encoder is not among the trainable weights
    return first.eval()  # tuned stages rebuild their inference form: load_state_dict bumps the versions
