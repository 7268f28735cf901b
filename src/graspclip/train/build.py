"""Building what a run trains from its config: the model, the datasets, saved model directories."""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn
from torch.utils.data import Dataset

from ..fileio import write_json_atomic
from ..errors import GraspclipError
from ..evaluate import EVAL_SEED
from .checkpoint import fresh_directory, replace_directory
from .config import FRESH_MODEL_OPTIONS, TrainConfig
from .sampler import MixedDataset

TRAINING_INFO_FILE = "training.json"  # written beside a saved model: which step, which validation


def trainable_parameters(model: nn.Module) -> list[nn.Parameter]:
    if hasattr(model, "trainable_parameters"):
        return list(model.trainable_parameters())
    return [p for p in model.parameters() if p.requires_grad]


def reinitialise(model: nn.Module, names: tuple[str, ...]) -> None:
    """Fresh weights (from the current RNG) for each named submodule: every layer's own
    ``reset_parameters``, children before their parents, so a parent's own rule (FAG's gates at 0,
    a zero-initialised gate) has the last word."""
    for name in names:
        module = trained_submodule(model, name, "--reinit")
        for sub in reversed(list(module.modules())):
            if hasattr(sub, "reset_parameters"):
                sub.reset_parameters()


def freeze(model: nn.Module, names: tuple[str, ...]) -> None:
    """No gradient for each named submodule: the optimizer leaves it out, and the backward pass
    stops below the first module that trains."""
    for name in names:
        trained_submodule(model, name, "--freeze").requires_grad_(False)


def trained_submodule(model: nn.Module, name: str, flag: str) -> nn.Module:
    trained = {id(p) for p in trainable_parameters(model)}
    try:
        module = model.get_submodule(name)
    except AttributeError:
        raise GraspclipError(f"{flag} {name}: the model has no such module (e.g. fusion.fine.grounding; "
                             "see `print(model)`)") from None
    params = list(module.parameters())
    if not params or any(id(p) not in trained for p in params):
        raise GraspclipError(f"{flag} {name}: not a module this model trains (the encoders are frozen)")
    return module


def make_optimizer(cfg: TrainConfig, model: nn.Module) -> torch.optim.Optimizer:
    """Adam or AdamW (``cfg.optimizer``) over the trainable parameters; with ``reinit_lr_scale`` the
    --reinit modules' parameters form a second group whose ``lr_scale`` the schedule multiplies in."""
    params = [p for p in trainable_parameters(model) if p.requires_grad]  # not the --freeze modules
    fresh = {id(p) for name in (cfg.reinit or ()) for p in model.get_submodule(name).parameters()}
    groups = [{"params": [p for p in params if id(p) not in fresh], "lr_scale": 1.0}]
    if fresh:
        groups.append({"params": [p for p in params if id(p) in fresh], "lr_scale": cfg.reinit_lr_scale})
    kind = torch.optim.AdamW if cfg.optimizer == "adamw" else torch.optim.Adam
    return kind(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)


def build_model(cfg: TrainConfig) -> nn.Module:
    """GraspCLIP from the config's preset / encoder / fusion, or the ``init`` model to fine-tune."""
    from ..models import GraspCLIP, ModelConfig
    from ..models.config import DEFAULT_PRESET

    asked = {k: getattr(cfg, k) for k in ("preset", "encoder", "encoder_options", "fusion")
             if getattr(cfg, k) is not None}
    if cfg.init:
        # Encoder options override the saved ones rather than clash: they name machine-local things
        # (a CLIP weights file), not a different network.
        model = GraspCLIP.from_pretrained(cfg.init, encoder_options=asked.pop("encoder_options", None))
        saved = model.config.to_dict()
        clash = [f"{k} {v!r} (the model has {saved[k]!r})" for k, v in asked.items()
                 if (list(v) if isinstance(v, tuple) else v) != saved[k]]
        if clash:
            raise GraspclipError(f"--init {cfg.init} was trained with other settings: {', '.join(clash)}; "
                                 "leave these options out to fine-tune it as it is")
        options = dict(cfg.model_options or {})
        shape = _pop_decoder_shape(options)
        if options:
            model.set_training_options(**options)
        if shape:  # TrainConfig.validate: only with --reinit decoder
            model.replace_decoder(**shape)
        if cfg.reinit:
            reinitialise(model, cfg.reinit)
        if cfg.freeze:
            freeze(model, cfg.freeze)
        return model
    preset = asked.pop("preset", DEFAULT_PRESET)
    options = {k: v for k, v in (cfg.model_options or {}).items() if k != "decoding"}  # a fresh model has the preset's
    input_size = options.pop("input_size", None)
    shape = _pop_decoder_shape(options)
    config = ModelConfig.from_preset(preset, **asked, **options)
    if shape:
        config = config.with_decoder(**shape)
    return GraspCLIP(config if input_size is None else config.resized(input_size))


def _pop_decoder_shape(options: dict) -> dict:
    """The decoder-shape options (``FRESH_MODEL_OPTIONS``), taken out of a run's model options."""
    return {k: options.pop(k) for k in FRESH_MODEL_OPTIONS if k in options}


def open_dataset(cfg: TrainConfig, model: nn.Module, side: str) -> Dataset:
    """The split's ``side``, letterboxed to the model's input as ``predict`` does; on the train
    side with ``mix_data``, the share ``mix_ratio`` of each epoch drawn from that dataset's
    ``mix_split`` train side (:class:`MixedDataset`)."""
    from ..data.augment import Augment
    from ..data.dataset import GraspDataset, has_masks

    train = side == "train"

    def grasp_dataset(root: str, split: str) -> GraspDataset:
        extra = {}
        if train:  # the cheaper target forms the model's loss takes, and its auxiliary target masks
            extra = dict(sparse_angle=sparse_heads(model),
                         target_mask=getattr(model.config, "target_weight", 0) > 0,
                         object_mask=getattr(model.config, "object_weight", 0) > 0,
                         category_mask=getattr(model.config, "category_weight", 0) > 0)
        else:
            extra = dict(with_masks=has_masks(root, split, side))  # failure modes of the validation
        return GraspDataset(root, split, side=side, image_size=model.config.input_size,
                            map_size=model.config.map_size if train else None, codec=model.codec,
                            templates=cfg.templates if train else "train", seed=cfg.seed if train else EVAL_SEED,
                            augment=Augment() if (train and cfg.augment) else None, fit="letterbox", **extra)

    if not train and cfg.val_data:
        return grasp_dataset(cfg.val_data, cfg.split)
    primary = grasp_dataset(cfg.data, cfg.split)
    if not (train and cfg.mix_data):
        return primary
    return MixedDataset(primary, grasp_dataset(cfg.mix_data, cfg.mix_split), cfg.mix_ratio, cfg.seed)


def sparse_heads(model: nn.Module) -> bool:
    """Whether the model's forward_features takes ``grasp_pixels`` (angle head at grasp pixels only)."""
    import inspect

    fn = getattr(model, "forward_features", None)
    return fn is not None and "grasp_pixels" in inspect.signature(fn).parameters


VALIDATION_SIDES = ("val", "test")  # validate on a split's val side where it has one (imported datasets)


def validation_side(cfg: TrainConfig) -> str:
    if cfg.val_data:  # another dataset (seed): its whole split is unseen (test side unless --val-side)
        return cfg.val_side
    return _own_validation_side(cfg)


def _own_validation_side(cfg: TrainConfig) -> str:
    """Where a run validates (and picks RUN/best): the split's ``val`` side when the dataset has
    one, so that choosing a checkpoint never looks at the test side; else ``test`` (generated
    datasets have no val side; their validation is a progress report, and the shipped model is
    the final step's, not the best)."""
    from ..data.format import read_manifest
    from ..data.splits import dataset_splits

    sides = dataset_splits(read_manifest(cfg.data)).get(cfg.split, ())
    return next((side for side in VALIDATION_SIDES if side in sides), "test")


def save_model(model: nn.Module, directory: Path, info: dict) -> None:
    """``save_pretrained`` into a fresh temporary directory, then swapped into place."""
    tmp = fresh_directory(directory.with_name(directory.name + ".tmp"))
    model.save_pretrained(tmp)
    write_json_atomic(tmp / TRAINING_INFO_FILE, info)
    replace_directory(tmp, directory)
