"""TrainConfig: every choice of a training run, saved as RUN/config.json.

A run directory is resumed when it is trained again, so the config also decides what a resume may
change. ``RUNTIME_FIELDS`` (how long to train, how often to log, evaluate and checkpoint, workers,
cache, device) may differ between the interrupted and the resumed invocation: none of them changes
the sequence of weights. Every other field must match, or the resumed run would silently be a
different experiment.

Model fields (``preset``, ``encoder``, ``encoder_options``, ``fusion``) default to ``None``: the
model's own default (the cpu preset, the offline encoder, COG + FAG), or with ``init`` the saved
model's values; an explicit value that contradicts the ``init`` model is an error.

Fine-tuning on imported data (docs/importing.md): ``split`` may name the dataset's own splits
(Cornell's ``image_wise``, ...); ``mix_data`` / ``mix_split`` / ``mix_ratio`` mix the train side
of a second dataset (a generated one, to keep the task-oriented skills) into every epoch, as the
share ``mix_ratio`` of its samples (:class:`graspclip.train.sampler.MixedDataset`). They change
the weights, so a resume with another ratio is refused.

Each field is also ``graspclip train``'s option of the same name (``graspclip.fields.option``: its
help, spelling and range; the annotation: its type and ``Literal`` choices), and ``validate``
checks the types, choices and ranges from the same fields before what they cannot say.
"""

from __future__ import annotations

import functools
import json
import math
import os
import typing
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, Literal

from ..data.splits import SPLITS
from ..errors import GraspclipError
from ..fields import INF, check_fields, option
from ..ontology import TemplateSet

PAPER_LR = 1e-4  # the paper: Adam with an initial learning rate of 1e-4 ...
DEFAULT_WEIGHT_DECAY = 1e-4  # ... "and weight decay" (value not given; 1e-4 is CLIPort's)
PAPER_BATCH_SIZE = 1
PAPER_EPOCHS = 500  # used when neither epochs nor steps is given
DEFAULT_EVAL_EVERY = 500  # steps; 0 = validate only at the end
DEFAULT_LOG_EVERY = 10
DEFAULT_CHECKPOINT_EVERY = 200
Device = Literal["auto", "cpu", "cuda"]
DEVICES: tuple[str, ...] = typing.get_args(Device)
ValidationSide = Literal["test", "train"]  # of --val-data's split (another seed: both unseen)
Optimizer = Literal["adamw", "adam"]
# adam: torch's Adam, its weight decay an L2 term added to the gradient; Adam's per-parameter scaling turns
# that term, in a parameter with no other gradient, into a pull of ~lr per step towards 0, which switched
# every trained model's FAG off (gates at 0, branches decayed to 0: docs/training.md, Study 22).
# adamw: decoupled decay (w *= 1 - lr * weight_decay per step), which leaves a gated-off branch alive.
DEFAULT_OPTIMIZER = "adamw"
# What a run's config.json written before a field existed trained with (TrainConfig.load_run).
LEGACY_RUN_VALUES = {"optimizer": "adam"}
LRSchedule = Literal["constant", "cosine"]  # cosine: linear warm-up over warmup_steps, then cosine decay to 0
# ModelConfig fields a run may set through model_options, also on an --init model (they change
# the loss, add an auxiliary head or a trainable copy of encoder stages (tune_high, tune_mid), or the input size
# (ModelConfig.resized), but no existing weight's shape).
MODEL_OPTIONS = ("beta", "gamma", "angle_pos_weight", "angle_label_sigma", "target_weight", "object_weight",
                 "category_weight", "category_level", "rank_weight", "ground_skip", "mid_fag", "tune_high", "tune_mid",
                 "decoding", "input_size")
# ModelConfig fields that set trained weights' shapes: a fresh model takes them, an --init model only
# with --reinit decoder (a new decoder of that shape, trained afresh under the init's fusion).
FRESH_MODEL_OPTIONS = ("decoder_dims", "decoder_upsample")
BOOL_MODEL_OPTIONS = ("ground_skip", "mid_fag", "tune_high", "tune_mid")
INT_MODEL_OPTIONS = ("input_size",)  # positive integers (ModelConfig checks the multiple of its stride)
STRING_MODEL_OPTIONS = ("category_level",)  # ModelConfig checks the choices when the run builds its model
DECODING_CHOICES = ("preset",)  # model_options decoding: reset decode-only codec fields to the preset's

DEFAULT_MIX_SPLIT = "scene"  # a generated dataset's split whose train side is mixed in

# A run directory (graspclip.train.loop writes them).
CONFIG_FILE = "config.json"  # the TrainConfig: a second invocation resumes when it matches
SUMMARY_FILE = "summary.json"
BEST_DIR = "best"  # the model with the best validation success
FINAL_DIR = "final"  # the model after the last step

RUNTIME_FIELDS = frozenset({"out", "epochs", "steps", "validation", "val_data", "val_side", "eval_every", "eval_samples",
                            "log_every", "checkpoint_every", "num_workers", "cache", "use_cache", "device", "threads"})
_PATH_FIELDS = ("data", "out", "init", "distill", "cache", "mix_data", "val_data")
_SPLIT_HELP = f"{', '.join(SPLITS)}, or an imported dataset's own (image_wise, ...)"

# The command line's sections (graspclip.commands.options builds `graspclip train`'s options from
# these fields: the annotation gives the type and choices, the metadata the help and spelling).
_data = functools.partial(option, group="data and run")
_model = functools.partial(option, group="model")
_optim = functools.partial(option, group="optimisation")
_running = functools.partial(option, group="running")
_POSITIVE, _NATURAL = (1, INF), (0, INF)


@dataclass
class TrainConfig:
    data: str | None = _data(None, metavar="DIR", help="dataset directory (graspclip data generate, or data import)")
    split: str = _data("scene", metavar="NAME", help=f"split: {_SPLIT_HELP}")
    out: str | None = _data(None, metavar="RUN", help="run directory; an existing run is resumed")
    preset: str | None = _model(None, help="model size preset: cpu or paper (default: the model's, or --init's)")
    encoder: str | None = _model(None, help="frozen encoders: offline, clip-rn50, random "
                                            "(default: the model's, or --init's)")
    encoder_options: dict | None = _model(None, flag="--encoder-option",
                                          help="encoder option, e.g. weights=openai (repeatable)")
    fusion: tuple[str, ...] | None = _model(None, metavar="KIND",
                                            help="grounding per stage, e.g. cog fag (the model's default), cog cog, fag")
    model_options: dict | None = _model(None, flag="--model-option",
                                        help=f"loss or input option of the model ({', '.join(MODEL_OPTIONS)}), e.g. "
                                             "angle_label_sigma=2, target_weight=1 or input_size=320; for a fresh "
                                             f"model (or --init with --reinit decoder) also {', '.join(FRESH_MODEL_OPTIONS)}, e.g. decoder_dims=[16] "
                                             "(repeatable; docs/training.md)")
    init: str | None = _model(None, metavar="MODEL", help="fine-tune a saved model directory")
    reinit: tuple[str, ...] | None = _model(None, metavar="MODULE",
                                            help="submodules of the --init model to train afresh (new weights "
                                                 "under --seed), e.g. fusion.fine.grounding")
    freeze: tuple[str, ...] | None = _model(None, metavar="MODULE",
                                            help="submodules of the --init model to keep as they are (no gradient, "
                                                 "not in the optimizer), e.g. fusion high_stage mid_stage: a "
                                                 "--reinit decoder then trains alone, at a fraction of a step's cost")
    distill: str | None = _model(None, metavar="MODEL",
                                 help="a trained model whose output maps are a second target (its quality map "
                                      "everywhere, its angles and widths where it sees grasps; train.distill)")
    mix_data: str | None = _data(None, metavar="DIR",
                                 help="a second (generated) dataset whose training samples are mixed into every epoch")
    mix_split: str = _data(DEFAULT_MIX_SPLIT, metavar="NAME", help="the --mix-data split whose train side is mixed in")
    mix_ratio: float = _data(0.0, metavar="R", help="share of each epoch's samples taken from --mix-data, in (0, 1)")
    epochs: int | None = _optim(None, range=_POSITIVE, help=f"epochs (default {PAPER_EPOCHS}, the paper's)")
    steps: int | None = _optim(None, range=_POSITIVE, help="optimizer steps in all (overrides --epochs)")
    batch_size: int = _optim(PAPER_BATCH_SIZE, range=_POSITIVE,
                             help="per process; the global batch is batch size x world size")
    lr: float = _optim(PAPER_LR, help="Adam learning rate")
    lr_schedule: LRSchedule = _optim("constant", help="constant, or cosine decay to 0 over --schedule-steps")
    warmup_steps: int = _optim(0, range=_NATURAL, help="linear warm-up")
    schedule_steps: int | None = _optim(None, help="length of the cosine decay in steps (fixed when the run starts, "
                                                   "so --steps may grow)")
    weight_decay: float = _optim(DEFAULT_WEIGHT_DECAY, range=_NATURAL, help="weight decay (see --optimizer)")
    optimizer: Optimizer = _optim(DEFAULT_OPTIMIZER, help="adamw: decoupled weight decay; adam: torch's Adam, "
                                  "decay added to the gradient, which switches gated-off branches off for good "
                                  "(docs/training.md)")
    reinit_lr_scale: float = _optim(1.0, range=(0, INF), help="learning rate of the --reinit modules relative to "
                                    "--lr (a fresh block in a trained model may learn faster than the rest)")
    distill_weight: float = _optim(1.0, range=(0, INF), help="weight of the --distill term beside the labels' loss")
    distill_quality_weight: float = _optim(1.0, range=_NATURAL, help="weight of the teacher's quality map within "
                                           "the --distill term (0: its angles and widths only, the labels alone "
                                           "say where the grasps are)")
    seed: int = _optim(0, help="every random stream of the run")
    augment: bool = _data(False, help="flip / rotate / shift / colour jitter")
    templates: TemplateSet = _data("train", help="instruction templates to train on")
    validation: bool = _running(True, flag="--no-eval", help="no validation at all (no RUN/best)")
    val_data: str | None = _running(None, metavar="DIR",
                                    help="validate on this dataset's split test side (another seed) instead of "
                                         "--data's, so RUN/best is never picked on the test side")
    val_side: ValidationSide = _running("test", help="with --val-data: the side of its split to validate on; "
                                        "every side of another seed is unseen, and a generated dataset's train "
                                        "side has four times the scenes of its test side (less noisy choices)")
    eval_every: int = _running(DEFAULT_EVAL_EVERY, range=_NATURAL,
                               help="validate every N steps and at the end (0: only at the end)")
    eval_samples: int | None = _running(None, range=_POSITIVE,
                                        help="validate on N evenly spaced test samples (default all)")
    log_every: int = _running(DEFAULT_LOG_EVERY, range=_NATURAL, help="log every N steps")
    checkpoint_every: int = _running(DEFAULT_CHECKPOINT_EVERY, range=_NATURAL, help="checkpoint every N steps")
    num_workers: int = _running(0, range=_NATURAL, help="data loader processes")
    cache: str | None = _running(None, metavar="DIR", help="feature cache (default ~/.cache/graspclip/features)")
    use_cache: bool = _running(True, flag="--no-cache", help="run the frozen encoders on every step")
    device: Device = _running("auto", help="where to train")
    threads: int | None = _running(None, range=_POSITIVE,
                                   help="torch intra-op threads per process (default torch's; on shared cores, try 1)")

    def __post_init__(self) -> None:
        if self.fusion is not None:
            self.fusion = tuple(self.fusion)
        if self.reinit is not None:
            self.reinit = tuple(self.reinit)
        if self.freeze is not None:
            self.freeze = tuple(self.freeze)

    # ---- checks ---------------------------------------------------------------------------
    def validate(self, need_data: bool = True) -> "TrainConfig":
        """Raise a GraspclipError naming the first bad option; ``need_data=False`` when the caller
        passes a dataset object instead of a directory."""

        def fail(msg: str):
            raise GraspclipError(f"invalid training config: {msg}")

        if need_data and not self.data:
            fail("no dataset given (--data DIR)")
        if not self.out:
            fail("no run directory given (--out RUN)")
        # Types, choices and ranges from the annotations and option(range=...); then what they cannot say.
        check_fields(type(self), {f.name: getattr(self, f.name) for f in fields(self)}, fail)
        problem = _split_problem(self.data, self.split, "--data", "--split")
        if problem:
            fail(problem)
        if not 0.0 <= self.mix_ratio < 1.0:
            fail(f"mix_ratio (--mix-ratio) must be in [0, 1), got {self.mix_ratio!r}")
        if self.mix_ratio > 0 and not self.mix_data:
            fail(f"mix_ratio {self.mix_ratio} needs a dataset to mix in (--mix-data DIR)")
        if self.mix_data:
            from ..data.format import MANIFEST

            if not self.mix_ratio > 0:
                fail(f"--mix-data {self.mix_data} needs --mix-ratio R in (0, 1): the share of generated samples")
            if not (Path(self.mix_data) / MANIFEST).is_file():
                fail(f"--mix-data {self.mix_data} is not a dataset (no {MANIFEST}); "
                     "make one with `graspclip data generate`")
            problem = _split_problem(self.mix_data, self.mix_split, "--mix-data", "--mix-split")
            if problem:
                fail(problem)
        if self.val_side != "test" and not self.val_data:
            fail(f"--val-side {self.val_side} needs --val-data DIR: a run's own data is validated on its "
                 "val or test side, never on the side it trains on")
        if self.val_data:
            from ..data.format import MANIFEST

            if not (Path(self.val_data) / MANIFEST).is_file():
                fail(f"--val-data {self.val_data} is not a dataset (no {MANIFEST})")
        if self.lr_schedule == "cosine" and not (self.schedule_steps and self.schedule_steps > 0):
            fail("lr_schedule cosine needs schedule_steps (--schedule-steps N), the length of the decay")
        settable = (*MODEL_OPTIONS, *FRESH_MODEL_OPTIONS)
        unknown = sorted(set(self.model_options or {}) - set(settable))
        if unknown:
            fail(f"model_options {unknown} cannot be set by a run; choose from {', '.join(settable)}")
        for name, value in (self.model_options or {}).items():
            if name in FRESH_MODEL_OPTIONS:
                if self.init and "decoder" not in (self.reinit or ()):
                    fail(f"model option {name} sets the shapes of the decoder's weights: with --init {self.init} "
                         "it needs --reinit decoder (a new decoder, trained afresh), or leave it out")
                if not (isinstance(value, list) and value
                        and all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value)):
                    fail(f"model option {name} must be a list of positive integers, e.g. {name}=[16], got {value!r}")
                continue
            if name == "decoding":
                if value not in DECODING_CHOICES:
                    fail(f"model option decoding must be one of {', '.join(DECODING_CHOICES)}, got {value!r}")
                continue
            if name in STRING_MODEL_OPTIONS:
                if not isinstance(value, str):
                    fail(f"model option {name} must be a name, got {value!r}")
                continue
            if name in INT_MODEL_OPTIONS:
                if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                    fail(f"model option {name} must be a positive integer, got {value!r}")
                continue
            if name in BOOL_MODEL_OPTIONS:
                if not isinstance(value, bool):
                    fail(f"model option {name} must be true or false, got {value!r}")
                continue
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not value >= 0:
                fail(f"model option {name} must be a number >= 0, got {value!r}")
        if not self.lr > 0:
            fail(f"lr must be > 0, got {self.lr!r}")
        if self.reinit and not self.init:
            fail("--reinit names modules of an --init model; a run without --init trains every module afresh")
        if self.freeze and not self.init:
            fail("--freeze keeps modules of an --init model as they are; a fresh model's are untrained")
        both = sorted(set(self.freeze or ()) & set(self.reinit or ()))
        if both:
            fail(f"--freeze and --reinit both name {', '.join(both)}: a module is either trained afresh or kept")
        if self.reinit_lr_scale != 1.0 and not self.reinit:
            fail("--reinit-lr-scale sets the rate of the --reinit modules; name them with --reinit")
        if self.distill_weight != 1.0 and not self.distill:
            fail("--distill-weight weighs the --distill term; name the teacher with --distill MODEL")
        if self.distill_quality_weight != 1.0 and not self.distill:
            fail("--distill-quality-weight weighs the teacher's quality map; name the teacher with --distill MODEL")
        if not self.distill_weight > 0:
            fail(f"distill_weight must be > 0, got {self.distill_weight!r}")
        if not self.reinit_lr_scale > 0:
            fail(f"reinit_lr_scale must be > 0, got {self.reinit_lr_scale!r}")
        return self

    def resolved(self) -> "TrainConfig":
        """A copy with absolute paths, so a resume from another working directory still matches."""
        values = asdict(self)
        for name in _PATH_FIELDS:
            if values[name]:
                values[name] = os.path.abspath(os.path.expanduser(values[name]))
        return TrainConfig(**values)

    def lr_factor(self, step: int) -> float:
        """The learning rate of optimizer step ``step`` (0-based) relative to ``lr``."""
        warm = min(1.0, (step + 1) / self.warmup_steps) if self.warmup_steps else 1.0
        if self.lr_schedule == "constant":
            return warm
        t = min(step, self.schedule_steps) / self.schedule_steps
        return warm * 0.5 * (1.0 + math.cos(math.pi * t))

    def total_steps(self, steps_per_epoch: int) -> int:
        if self.steps is not None:
            return self.steps
        return (self.epochs or PAPER_EPOCHS) * steps_per_epoch

    def resume_mismatches(self, saved: "TrainConfig", same_content: frozenset[str] = frozenset()) -> list[str]:
        """Fields that differ from the interrupted run's and would change its weights; ``same_content``:
        path fields whose text differs but whose content is the run's (``train.inputs.moved_fields``)."""
        mine, theirs = self.to_dict(), saved.to_dict()
        return [f"{k}: run has {theirs[k]!r}, now {mine[k]!r}" for k in mine
                if k not in RUNTIME_FIELDS and k not in same_content and mine[k] != theirs[k]]

    # ---- JSON / YAML ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for name in ("fusion", "reinit"):
            if d[name] is not None:
                d[name] = list(d[name])
        return d

    @classmethod
    def from_dict(cls, d: dict, source: str = "config") -> "TrainConfig":
        if not isinstance(d, dict):
            raise GraspclipError(f"{source} must be a mapping of training options")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise GraspclipError(f"{source}: unknown training options {unknown}; known: {sorted(known)}")
        try:
            return cls(**d)
        except (TypeError, ValueError) as exc:
            raise GraspclipError(f"{source}: {exc}") from exc

    @classmethod
    def load_run(cls, path: str | os.PathLike) -> "TrainConfig":
        """A run's own config.json; a field it lacks, written before the field existed, takes the value
        that run trained with (``LEGACY_RUN_VALUES``), so that it resumes as it was."""
        return cls.load(path, defaults=LEGACY_RUN_VALUES)

    @classmethod
    def load(cls, path: str | os.PathLike, defaults: dict | None = None) -> "TrainConfig":
        """Read a ``.json``, ``.yaml`` or ``.yml`` config file (``defaults``: values of the fields it lacks)."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise GraspclipError(f"cannot read config file {path}: {exc.strerror or exc}") from None
        try:
            if path.suffix.lower() in (".yaml", ".yml"):
                import yaml

                d = yaml.safe_load(text)
            else:
                d = json.loads(text)
        except Exception as exc:  # yaml.YAMLError / json.JSONDecodeError, with their line numbers
            raise GraspclipError(f"config file {path} does not parse: {exc}") from None
        if defaults and isinstance(d, dict):
            d = {**defaults, **d}
        return cls.from_dict(d or {}, source=str(path))

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"


def _split_problem(data: str | None, split: str, data_flag: str, split_flag: str) -> str | None:
    """Why ``split`` is not a split of the dataset ``data`` (its own names when it is imported; the
    generated ones when the dataset cannot be read yet), or None."""
    from ..data.format import MANIFEST
    from ..data.splits import SPLITS, dataset_splits, split_choice_error

    splits = {name: () for name in SPLITS}
    readable = False
    if data and (Path(data) / MANIFEST).is_file():
        try:
            manifest = json.loads((Path(data) / MANIFEST).read_text(encoding="utf-8"))
            splits, readable = dataset_splits(manifest), True
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            pass  # a broken manifest is reported, naming its file, when the dataset is opened
    problem = split_choice_error(splits, split, None, f"{data_flag} {data}" if data else "a generated dataset")
    if problem and data and not readable:
        problem += f" (and {data_flag} {data} has no readable {MANIFEST}, so its own split names are unknown)"
    return f"{split_flag}: {problem}" if problem else None
