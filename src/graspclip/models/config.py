"""ModelConfig: everything needed to rebuild a GraspCLIP network, saved as config.json.

Presets are data (``PRESETS``): ``from_preset(name, **overrides)``. They fix sizes, not the
encoder (default ``offline``; the paper's is ``encoder="clip-rn50"`` with CLIP weights).

* ``paper``: the paper's sizes for a 320-px input. With ``encoder="clip-rn50"``: v_high 10x10x1024
  (after the trainable 2048 -> 1024 projection), v_mid 20x20x1024, v_low 80x80x256, v_cog
  40x40x256, v_fag 160x160x64, v_pred 320x320x16. The paper's v_pred is "640x640" for a 640
  input; for a 320 input we keep it at the input resolution (the decoder upsamples x2 once).
* ``cpu``: for CPU inference: 224-px input, narrower channels (attention heads as wide as the
  paper preset's, 32), maps at half the input resolution (112x112), and codec lengths scaled by
  224/320 so a grasp keeps its size in the original image of the dataset's 320-px scenes.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Sequence

from ..errors import GraspclipError
from ..maps import DEFAULT_JAW_HEIGHT_PX, MAX_WIDTH_PX, PEAK_MIN_DISTANCE_PX, GraspMapCodec
from .encoders import DEFAULT_ENCODER
from .fusion import CategoryLevel, normalise_fusion

DEFAULT_PRESET = "cpu"
STRIDE_HIGH = 32  # coarsest visual map; the input side must be a multiple of it
STRIDE_FAG = 2  # v_fag's stride (the paper: 160 x 160 for a 320 input)
_CPU_SCALE = 224 / 320  # the cpu preset's input size relative to the dataset's 320-px scenes

# What makes the model listen to the instruction (both presets). Measured by
# benchmarks/bench_language_gain.py (scene split, 200 test samples, top-1 with each sample's own
# instruction vs another instruction of the same scene), cpu preset, beta 20: with text_norm 19.5
# vs 8.0 % after 1000 steps, without it 6.0 vs 6.5 % after 500 (the earlier shipped model, beta 1
# and no text_norm, 12.5 vs 12.5 % after 2200). text_norm: see fusion.text_norm. beta: the paper
# gives no value; the location BCE, averaged over every pixel, was 5x smaller than the angle and
# width terms at the start of that model's training and 15-20x smaller once the background was
# learned, and it alone says which object and part the task wants.
_LANGUAGE_DEFAULTS = dict(text_norm=True, beta=20.0)

PRESETS: dict[str, dict] = {
    "paper": dict(input_size=320, map_size=320, high_dim=1024, stage_dims=(256, 64), num_heads=8, ffn_ratio=4,
                  decoder_dims=(32, 16, 16), decoder_upsample=(2, 1, 1), codec=GraspMapCodec().to_dict(),
                  **_LANGUAGE_DEFAULTS),
    "cpu": dict(input_size=224, map_size=112, high_dim=128, stage_dims=(64, 16), num_heads=2, ffn_ratio=2,
                decoder_dims=(16, 16, 16), decoder_upsample=(1, 1, 1),
                codec=GraspMapCodec(max_width=MAX_WIDTH_PX * _CPU_SCALE, jaw_height=DEFAULT_JAW_HEIGHT_PX * _CPU_SCALE,
                                    peak_min_distance=PEAK_MIN_DISTANCE_PX * _CPU_SCALE,
                                    quality_sigma=1.0, width_sigma=0.5).to_dict(),
                **_LANGUAGE_DEFAULTS),
}
_CPU = PRESETS[DEFAULT_PRESET]
_TUPLE_FIELDS = ("fusion", "stage_dims", "decoder_dims", "decoder_upsample")
# Fields added after models were saved, with the value that reproduces those models: a config.json
# without the key was written before the field existed (new fields whose default is the old
# behaviour need no entry).
_ABSENT_MEANS = {"text_norm": False}


@dataclass
class ModelConfig:
    encoder: str = DEFAULT_ENCODER
    encoder_options: dict = field(default_factory=dict)  # e.g. {"weights": "openai"} for clip-rn50
    preset: str = DEFAULT_PRESET
    fusion: tuple[str, ...] = ("cog", "fag")
    input_size: int = _CPU["input_size"]  # square letterboxed input, pixels
    map_size: int = _CPU["map_size"]  # square output maps, pixels
    high_dim: int = _CPU["high_dim"]  # v_high channels after the trainable projection
    stage_dims: tuple[int, int] = _CPU["stage_dims"]  # v_cog, v_fag channels
    num_heads: int = _CPU["num_heads"]
    ffn_ratio: int = _CPU["ffn_ratio"]
    decoder_dims: tuple[int, ...] = _CPU["decoder_dims"]  # the last is v_pred's channels
    decoder_upsample: tuple[int, ...] = _CPU["decoder_upsample"]
    codec: dict = field(default_factory=lambda: dict(_CPU["codec"]))
    beta: float = _CPU["beta"]  # weight of the location (quality) loss
    gamma: float = 1.0  # weight of the orientation loss
    angle_pos_weight: float = 10.0  # positive-bin weight in the orientation BCE (see grasp_loss)
    text_norm: bool = _CPU["text_norm"]  # LayerNorm on the language before COG / FAG (fusion.text_norm)
    angle_label_sigma: float = 0.0  # circular smooth angle labels, Gaussian sigma in bins (0: one-hot, the paper's)
    target_weight: float = 0.0  # weight of the auxiliary target-part mask loss (0: no such head, the paper's)
    object_weight: float = 0.0  # weight of the target-object mask loss on v_cog (0: no such head, the paper's)
    category_weight: float = 0.0  # weight of the every-object category loss (0: no such head, the paper's)
    category_level: CategoryLevel = "high"  # the fusion map the category head reads (fusion.CATEGORY_LEVELS)
    rank_weight: float = 0.0  # weight of the quality map's spatial cross-entropy (decoder.rank_loss; 0: BCE only, the paper's)
    ground_skip: bool = False  # the sentence also gates the coarse stage's /16 skip (fusion.SkipGate)
    mid_fag: bool = False  # a FAG block also on the coarse stage's fused /16 map (fusion.TaskOrientedFusion)
    tune_high: bool = False  # train a copy of the encoder's mid -> high stages (encoders.TunedStage; frozen: the paper's)
    tune_mid: bool = False  # also train a copy of its low -> mid stages (needs tune_high; frozen: the paper's)

    def __post_init__(self) -> None:
        for name in _TUPLE_FIELDS:
            setattr(self, name, tuple(getattr(self, name)))
        self.validate()

    @classmethod
    def from_preset(cls, name: str = DEFAULT_PRESET, **overrides) -> "ModelConfig":
        if name not in PRESETS:
            raise GraspclipError(f"unknown preset {name!r}; choose one of {', '.join(sorted(PRESETS))}")
        values = {**PRESETS[name], "preset": name, **overrides}
        values["codec"] = dict(values["codec"])
        return cls(**values)

    def resized(self, input_size: int) -> "ModelConfig":
        """The same network fed ``input_size``-px images: the maps follow (input / STRIDE_FAG x the
        decoder's upsampling) and the codec's input-pixel lengths scale by the size ratio
        (``GraspMapCodec.rescaled``); map-pixel smoothing and angle fields stay. Trained weights
        carry over: every trainable layer is convolutional or attention, with no position embedding."""
        ratio = input_size / self.input_size
        return replace(self, input_size=input_size,
                       map_size=input_size // STRIDE_FAG * math.prod(self.decoder_upsample),
                       codec=self.codec_obj.rescaled(ratio).to_dict())  # validated again by __post_init__

    def with_decoder(self, decoder_dims: Sequence[int] | None = None,
                     decoder_upsample: Sequence[int] | None = None) -> "ModelConfig":
        """The same network with decoder blocks of these widths and upsampling factors (None: as
        now); the maps follow (input / STRIDE_FAG x the product of the factors)."""
        dims = tuple(self.decoder_dims if decoder_dims is None else decoder_dims)
        upsample = tuple(self.decoder_upsample if decoder_upsample is None else decoder_upsample)
        return replace(self, decoder_dims=dims, decoder_upsample=upsample,
                       map_size=self.input_size // STRIDE_FAG * math.prod(upsample))

    @property
    def codec_obj(self) -> GraspMapCodec:
        return GraspMapCodec.from_dict(self.codec)

    def validate(self) -> None:
        from .config_checks import check_model_values

        def fail(msg):
            raise GraspclipError(f"invalid model config: {msg}")

        # Types and ranges first: the checks below (and the network) assume them.
        check_model_values(type(self), {f.name: getattr(self, f.name) for f in fields(self)}, fail)
        coarse, fine = normalise_fusion(self.fusion)
        if self.input_size <= 0 or self.input_size % STRIDE_HIGH:
            fail(f"input_size must be a positive multiple of {STRIDE_HIGH}, got {self.input_size}")
        if len(self.decoder_dims) != len(self.decoder_upsample) or not self.decoder_dims:
            fail("decoder_dims and decoder_upsample must have the same, non-zero length")
        expected = self.input_size // STRIDE_FAG * math.prod(self.decoder_upsample)
        if self.map_size != expected:
            fail(f"map_size {self.map_size} != input_size / {STRIDE_FAG} x prod(decoder_upsample) = {expected}")
        for kind, dim in ((coarse, self.high_dim), (fine, self.stage_dims[0])):
            if kind == "fag" and dim % self.num_heads:
                fail(f"num_heads {self.num_heads} must divide the FAG width {dim}")
        if self.tune_mid and not self.tune_high:
            fail("tune_mid needs tune_high (the tuned mid level feeds the tuned high stages)")
        if min(self.beta, self.gamma, self.angle_pos_weight) < 0:
            fail("beta, gamma and angle_pos_weight must be >= 0")
        try:
            self.codec_obj
        except (TypeError, ValueError) as exc:
            fail(f"codec: {exc}")

    # ---- JSON ---------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = asdict(self)
        for name in _TUPLE_FIELDS:
            d[name] = list(d[name])
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        from .config_checks import check_model_values

        def fail(msg):
            raise GraspclipError(f"invalid model config: {msg}")

        unknown = set(d) - {f.name for f in fields(cls)}
        if unknown:
            raise GraspclipError(f"unknown model config keys: {sorted(unknown)}")
        values = {**_ABSENT_MEANS, **d}
        # Before construction: __post_init__ turns lists into tuples, and tuple("abc") would pass.
        check_model_values(cls, values, fail)
        try:
            return cls(**values)
        except (TypeError, ValueError) as exc:  # wrong value types in a hand-edited config.json
            raise GraspclipError(f"invalid model config: {exc}") from exc

    @classmethod
    def from_json(cls, text: str) -> "ModelConfig":
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise GraspclipError(f"model config is not valid JSON: {exc}") from exc
        if not isinstance(d, dict):
            raise GraspclipError("model config must be a JSON object")
        return cls.from_dict(d)
