"""Field-by-field checks of a model config: each value's type and range, named in the message.

A hand-edited ``config.json`` must fail with "num_heads must be an integer in 1..1024, got 0",
not with the ZeroDivisionError or comparison error the network would raise while being built.
Types come from the dataclass annotations (``graspclip.fields.check_fields``), so a field added to
``ModelConfig`` (or the map codec) is type-checked without being listed here; ranges are listed per field.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from ..fields import INF, check_fields

MAX_INPUT_SIZE = 2048  # the presets use 224 and 320; past this one map no longer fits a GPU
MAX_CHANNELS = 8192  # widest layer of any preset is 1024
MAX_HEADS = 1024
MAX_FFN_RATIO = 16
MAX_UPSAMPLE = 8  # per decoder stage
MAX_DECODER_STAGES = 8
MAX_ANGLE_BINS = 3600  # 0.05 degree bins; the paper's is 120

# field -> (low, high), inclusive, for a number or for every element of a tuple of numbers.
MODEL_RANGES: dict[str, tuple[float, float]] = {
    "input_size": (1, MAX_INPUT_SIZE), "map_size": (1, MAX_INPUT_SIZE), "high_dim": (1, MAX_CHANNELS),
    "stage_dims": (1, MAX_CHANNELS), "num_heads": (1, MAX_HEADS), "ffn_ratio": (1, MAX_FFN_RATIO),
    "decoder_dims": (1, MAX_CHANNELS), "decoder_upsample": (1, MAX_UPSAMPLE),
    "beta": (0, INF), "gamma": (0, INF), "angle_pos_weight": (0, INF), "angle_label_sigma": (0, INF),
    "target_weight": (0, INF), "object_weight": (0, INF), "category_weight": (0, INF), "rank_weight": (0, INF),
}
# field -> (shortest, longest) for the variable-length tuples.
MODEL_LENGTHS: dict[str, tuple[int, int]] = {"fusion": (1, 2), "decoder_dims": (1, MAX_DECODER_STAGES),
                                             "decoder_upsample": (1, MAX_DECODER_STAGES)}
CODEC_RANGES: dict[str, tuple[float, float]] = {
    "num_bins": (1, MAX_ANGLE_BINS), "max_width": (1e-6, INF), "centre_fraction": (1e-6, 1.0),
    "jaw_height": (1e-6, INF), "quality_sigma": (0, INF), "width_sigma": (0, INF), "peak_min_distance": (0, INF),
}


def check_model_values(config_cls: type, values: Mapping[str, Any], fail: Callable[[str], None]) -> None:
    """Every field of a model config (and of its map codec) present in ``values``."""
    from ..maps import GraspMapCodec

    check_fields(config_cls, values, fail, MODEL_RANGES, MODEL_LENGTHS)
    codec = values.get("codec")
    if isinstance(codec, dict):
        check_fields(GraspMapCodec, codec, fail, CODEC_RANGES, prefix="codec.")
