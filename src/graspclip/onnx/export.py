"""GraspCLIP -> three ONNX graphs (visual encoder, text encoder, fusion + decoder) and a config;
optionally a fourth, the model's second look (``graspclip.models.second_look``).

Why three graphs and not one: an image is encoded once and reused for many instructions (as
``GraspCLIP.encode_image`` allows), and the text encoder's tokenizer is not a graph: it ships
as ``tokenizer.json`` and runs in Python with ``tokenizers`` (no torch).

The legacy TorchScript exporter is used (``dynamo=False``): the dynamo exporter needs
``onnxscript``, which graspclip does not depend on. Each graph is checked against PyTorch with
ONNX Runtime before the export is declared done, so a tracing problem fails here, not on a robot.
"""

from __future__ import annotations

import shutil
import tempfile
import warnings
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..errors import GraspclipError
from . import format as fmt

CHECK_ATOL = 1e-4  # |ONNX - torch| allowed on any output when checking an export (float32 noise ~1e-6)
CHECK_INSTRUCTION = "use the knife to cut the apple"
CHECK_SEED = 0


class VisualGraph(nn.Module):
    """The image's features as the fusion graph takes them (``GraspCLIP.encode_visual_for_fusion``):
    with tuned stages (``tune_high``) they run here, once per image, not per instruction."""

    def __init__(self, model: nn.Module):
        super().__init__()
        self.model = model

    def forward(self, images: torch.Tensor):
        f = self.model.encode_visual_for_fusion(images)
        return f.low, f.mid, f.high


class TextGraph(nn.Module):
    """The transformer and the sentence pooling of ``models.minilm.MiniLM`` (mean over real
    tokens, L2-normalised); tokenisation stays outside the graph."""

    def __init__(self, transformer: nn.Module):
        super().__init__()
        self.transformer = transformer

    def forward(self, input_ids, attention_mask, token_type_ids):
        hidden = self.transformer(input_ids=input_ids, attention_mask=attention_mask,
                                  token_type_ids=token_type_ids).last_hidden_state
        weights = attention_mask.unsqueeze(-1).to(hidden.dtype)
        pooled = (hidden * weights).sum(1) / weights.sum(1).clamp(min=1.0)
        return nn.functional.normalize(pooled, dim=-1), hidden


class FusionGraph(nn.Module):
    def __init__(self, model: nn.Module):
        super().__init__()
        self.model = model

    def forward(self, low, mid, high, sentence, tokens, mask):
        from ..models.features import TextFeatures, VisualFeatures

        tuned = {"high_tuned": True} if getattr(self.model, "high_stage", None) is not None else {}
        out = self.model.forward_features(VisualFeatures(low, mid, high), TextFeatures(sentence, tokens, mask), **tuned)
        return out["quality"], out["angle"], out["width"]


class LookGraph(nn.Module):
    """The second look's scores of K crops (``SecondLook.candidate_scores`` after the cropping):
    the model's frozen encoder on the crops, their centre features, the classifier's match with the
    sentence's wanted categories, and the weighted sum with the model's own logit."""

    def __init__(self, model: nn.Module, look: nn.Module):
        super().__init__()
        self.model, self.look = model, look

    def forward(self, crops, sentence, quality):
        from ..models.second_look import centre_features

        v = self.model.encode_visual(crops)
        return self.look.scores(quality, self.look.match(centre_features(v.mid, v.high)[None], sentence))


def _text_parts(model):
    text = model.encoder.text
    tokenizer, transformer = getattr(text, "tokenizer", None), getattr(text, "model", None)
    if tokenizer is None or transformer is None or not hasattr(tokenizer, "backend_tokenizer"):
        raise GraspclipError(f"ONNX export supports the Hugging Face text encoders ('offline', 'random'); "
                             f"this model's encoder is {model.config.encoder!r}")
    return tokenizer, transformer


def _export(module: nn.Module, args: tuple, path: Path, inputs, outputs, dynamic_axes=None) -> None:
    module.eval()  # also after export: the exporter restores the *wrapper's* mode onto the children
    # Traced with gradients on: under no_grad some modules (nn.MultiheadAttention, in an encoder
    # or an older fusion) switch to fused eval kernels that have no ONNX symbolic.
    with torch.enable_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the tracer's and the deprecation notices are about torch, not us
        torch.onnx.export(module, args, str(path), dynamo=False, opset_version=fmt.OPSET, input_names=list(inputs),
                          output_names=list(outputs), dynamic_axes=dynamic_axes, do_constant_folding=True)
    module.eval()


def _check(path: Path, feeds: dict, expected, what: str) -> None:
    import onnxruntime as ort

    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    feeds = {k: v.numpy() if isinstance(v, torch.Tensor) else v for k, v in feeds.items()}
    got = session.run(None, fmt.declared_feeds(session, feeds))
    for name, a, b in zip(session.get_outputs(), got, expected):
        err = float(np.abs(a - b.numpy()).max())
        if a.shape != tuple(b.shape) or err > CHECK_ATOL:
            raise GraspclipError(f"ONNX export of the {what} does not match PyTorch on {name.name}: shape "
                                 f"{a.shape} vs {tuple(b.shape)}, max |diff| {err:.3g}")


def _export_look(model, look, sentence: torch.Tensor, path: Path) -> None:
    g = torch.Generator().manual_seed(CHECK_SEED)
    size, k = look.config.crop_input, look.config.top_k
    crops, quality = torch.rand(k, 3, size, size, generator=g), torch.rand(1, k, generator=g)
    graph = LookGraph(model, look.eval())
    axes = {"crops": {0: "candidates"}, "quality": {1: "candidates"}, "scores": {1: "candidates"}}
    _export(graph, (crops, sentence, quality), path, fmt.LOOK_INPUTS, fmt.LOOK_OUTPUTS, axes)
    _check(path, {"crops": crops, "sentence": sentence, "quality": quality}, (graph(crops, sentence, quality),),
           "second look")


@torch.inference_mode(False)
def export_onnx(model, out_dir: str | Path, look=None) -> Path:
    """Write the three graphs, the tokenizer and ``graspclip_onnx.json`` into ``out_dir``; with
    ``look`` (the model's ``SecondLook``) a fourth graph, ``second_look.onnx``."""
    from .. import __version__

    tokenizer, transformer = _text_parts(model)
    model = model.eval().cpu()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".export-", dir=out_dir))
    try:
        with torch.no_grad():
            s = model.config.input_size
            images = torch.rand(1, 3, s, s, generator=torch.Generator().manual_seed(CHECK_SEED))
            vis = VisualGraph(model)
            _export(vis, (images,), tmp / fmt.VISUAL, fmt.VISUAL_INPUTS, fmt.VISUAL_OUTPUTS)
            low, mid, high = vis(images)
            _check(tmp / fmt.VISUAL, {"images": images}, (low, mid, high), "visual encoder")

            tok = tokenizer([CHECK_INSTRUCTION], return_tensors="pt")
            ids = {k: tok[k].long() for k in fmt.TEXT_INPUTS}
            text = TextGraph(transformer)
            axes = {name: {1: "words"} for name in fmt.TEXT_INPUTS} | {"tokens": {1: "words"}}
            _export(text, tuple(ids.values()), tmp / fmt.TEXT, fmt.TEXT_INPUTS, fmt.TEXT_OUTPUTS, axes)
            sentence, tokens = text(*ids.values())
            _check(tmp / fmt.TEXT, ids, (sentence, tokens), "text encoder")

            max_tokens = int(model.encoder.max_tokens)
            n = tokens.shape[1]
            padded = torch.zeros(1, max_tokens, tokens.shape[2])
            padded[:, :n] = tokens
            mask = torch.zeros(1, max_tokens, dtype=torch.bool)
            mask[:, :n] = True
            fusion = FusionGraph(model)
            args = (low, mid, high, sentence, padded, mask)
            _export(fusion, args, tmp / fmt.FUSION, fmt.FUSION_INPUTS, fmt.FUSION_OUTPUTS)
            # Checked against the *unpadded* torch path: padding must change nothing.
            expected = fusion(low, mid, high, sentence, tokens, mask[:, :n])
            _check(tmp / fmt.FUSION, dict(zip(fmt.FUSION_INPUTS, args)), expected, "fusion + decoder")
            if look is not None:
                _export_look(model, look, sentence, tmp / fmt.LOOK)
        tokenizer.backend_tokenizer.save(str(tmp / fmt.TOKENIZER))
        fmt.write_config(tmp, model.config.to_dict(), max_tokens, __version__,
                         asdict(look.config) if look is not None else None)
        for item in tmp.iterdir():  # all checked: move into place
            item.replace(out_dir / item.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out_dir
