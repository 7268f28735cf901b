"""The ONNX export directory: file names, graph inputs/outputs, and its JSON config.

    DIR/visual.onnx       images (1, 3, S, S) float in [0, 1]          -> low, mid, high
    DIR/text.onnx         input_ids, attention_mask, token_type_ids (1, T) int64 -> sentence, tokens
    DIR/fusion.onnx       low, mid, high, sentence, tokens (1, MAX_T, D), mask (1, MAX_T) bool
                                                                        -> quality, angle, width (logits)
    DIR/second_look.onnx  (optional) crops (K, 3, C, C) in [0, 1], sentence (1, D), quality (1, K)
                                                                        -> scores (1, K)
    DIR/tokenizer.json    the text encoder's tokenizer (Hugging Face ``tokenizers`` format)
    DIR/graspclip_onnx.json   this format's version, the model config (codec included), opset

The fusion graph takes tokens padded to ``max_tokens``: a traced graph may keep the word count
it saw as a constant in its reshapes, and padded words are masked out of every attention, so
padding changes nothing (the export checks it against the unpadded PyTorch result). A graph
declares only the inputs it reads: a model whose FAG block is dead (every model trained with torch's
Adam, docs/training.md, Study 22) reads no words, so its fusion graph has no ``tokens`` or ``mask``;
callers offer every input and :func:`declared_feeds` passes each graph its own.
Both sides import this module; it needs only the standard library.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import GraspclipError

FORMAT = "graspclip-onnx"
FORMAT_VERSION = 1
CONFIG_NAME = "graspclip_onnx.json"
VISUAL, TEXT, FUSION, LOOK = "visual.onnx", "text.onnx", "fusion.onnx", "second_look.onnx"
TOKENIZER = "tokenizer.json"
OPSET = 17  # LayerNormalization is a single op from 17 on
VISUAL_INPUTS, VISUAL_OUTPUTS = ("images",), ("low", "mid", "high")
TEXT_INPUTS, TEXT_OUTPUTS = ("input_ids", "attention_mask", "token_type_ids"), ("sentence", "tokens")
FUSION_INPUTS = ("low", "mid", "high", "sentence", "tokens", "mask")
FUSION_OUTPUTS = ("quality", "angle", "width")
LOOK_INPUTS, LOOK_OUTPUTS = ("crops", "sentence", "quality"), ("scores",)


def declared_feeds(session, feeds: dict) -> dict:
    """The entries of ``feeds`` that an ONNX Runtime ``session``'s graph declares as inputs (the
    exporter drops an input the graph never reads, and ONNX Runtime refuses an undeclared one)."""
    names = {i.name for i in session.get_inputs()}
    return {k: v for k, v in feeds.items() if k in names}


def write_config(out_dir: Path, model_config: dict, max_tokens: int, version: str,
                 second_look: dict | None = None) -> Path:
    """``second_look``: the exported second look's config (``SecondLookConfig`` as a dict), if any."""
    files = {"visual": VISUAL, "text": TEXT, "fusion": FUSION, "tokenizer": TOKENIZER}
    doc = {"format": FORMAT, "format_version": FORMAT_VERSION, "graspclip_version": version, "opset": OPSET,
           "max_tokens": max_tokens, "files": files | ({"second_look": LOOK} if second_look else {}),
           "model_config": model_config}
    if second_look:
        doc["second_look"] = second_look
    path = Path(out_dir) / CONFIG_NAME
    path.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return path


def read_config(directory: str | Path) -> dict:
    directory = Path(directory)
    path = directory / CONFIG_NAME
    if not path.is_file():
        raise GraspclipError(f"{directory} is not a graspclip ONNX export: {CONFIG_NAME} is missing "
                             "(make one with `graspclip export --model M --out DIR`)")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise GraspclipError(f"{path}: not readable JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise GraspclipError(f"{path}: not a {FORMAT} config")
    if doc.get("format_version") != FORMAT_VERSION:
        raise GraspclipError(f"{path}: format version {doc.get('format_version')!r}; this graspclip reads "
                             f"version {FORMAT_VERSION} (re-export the model)")
    for name in (VISUAL, TEXT, FUSION, TOKENIZER) + ((LOOK,) if doc.get("second_look") else ()):
        if not (directory / name).is_file():
            raise GraspclipError(f"{directory}: {name} is missing; re-export the model")
    return doc
