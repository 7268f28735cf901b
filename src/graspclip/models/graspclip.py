"""GraspCLIP: frozen encoders -> Task-Oriented Fusion -> decoder, plus images in and grasps out.

    model = GraspCLIP.from_pretrained()                 # the shipped model, if installed
    grasps = model.predict(rgb, "use the knife to cut")  # [Grasp], original image pixels, best first
    enc = model.encode_image(rgb)                         # reuse an image for several instructions
    grasps = model.predict(enc, "hand me the knife")

Training sees only ``forward_features`` (encoder outputs can be cached once, since the encoders
are frozen) and ``loss``. ``save_pretrained`` writes the trainable weights (safetensors) and
config.json; the frozen encoder weights come back from their own packages.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch
from torch import nn

from ..errors import GraspclipError
from ..grasp import Grasp
from ..inference import AngleAtPeaks, LetterboxTransform, decode_grasps, letterbox, to_rgb_uint8
from .config import ModelConfig
from .decoder import HEADS, TARGET_HEAD, GraspDecoder, circular_label_kernel, grasp_loss
from .encoders import FrozenEncoder, create_encoder
from .features import TextFeatures, VisualFeatures
from .fusion import CATEGORY_HEAD, OBJECT_HEAD, TaskOrientedFusion
from .instructions import validate_instructions
from ..fileio import write_text_atomic
from .serialization import check_saved_model, save_safetensors_atomic

CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"
TEXT_CACHE_SIZE = 1024  # instructions whose text features are kept (an LRU)
ENCODER_PREFIX = "encoder."


def shipped_model_dir() -> Path:
    """Where a trained model ships inside the package (``graspclip/assets/model/``)."""
    return Path(str(resources.files("graspclip"))) / "assets" / "model"


@dataclass
class ImageEncoding:
    """An image's visual features and letterbox transform: ``predict`` accepts it in place of the
    image, so a new instruction on the same image costs only text + fusion + decoder."""

    visual: VisualFeatures
    transform: LetterboxTransform
    high_tuned: bool = False  # visual's upper levels already come from a model's tuned stages (tune_high, tune_mid)
    # The fusion's text-free parts (TaskOrientedFusion.prepare), filled by the first predict and kept
    # for the next instruction, with the token of the model (and weights) that computed them.
    prepared: tuple[object, dict[str, torch.Tensor]] | None = field(default=None, repr=False, compare=False)


def task_oriented_fusion(config: ModelConfig, encoder: FrozenEncoder) -> TaskOrientedFusion:
    """GraspCLIP's own fusion module, built for ``config`` on ``encoder``'s features."""
    return TaskOrientedFusion(config.fusion, encoder.channels, encoder.sentence_dim, encoder.token_dim,
                              config.high_dim, config.stage_dims, config.num_heads, config.ffn_ratio,
                              text_norm=config.text_norm, ground_skip=config.ground_skip,
                              object_head=config.object_weight > 0, mid_fag=config.mid_fag,
                              category_classes=category_classes(config), category_level=config.category_level)


def category_classes(config: ModelConfig) -> int:
    """The category head's outputs: the ontology's categories with a category loss, else none."""
    from ..ontology import load_ontology

    return len(load_ontology().categories) if config.category_weight > 0 else 0


# Builds the module between the encoders and the decoder; it returns {"v_fag": map} as TaskOrientedFusion does.
FusionFactory = Callable[[ModelConfig, FrozenEncoder], nn.Module]


class GraspCLIP(nn.Module):
    def __init__(self, config: ModelConfig | None = None, encoder: FrozenEncoder | None = None,
                 fusion: FusionFactory = task_oriented_fusion):
        """``encoder`` lets several models share one loaded encoder (it must match ``config.encoder``);
        ``fusion`` lets a baseline put its own module in Task-Oriented Fusion's place (CLIPort-S)."""
        super().__init__()
        self.config = config = config if config is not None else ModelConfig.from_preset()
        self.codec = config.codec_obj
        self.encoder = encoder if encoder is not None else create_encoder(config.encoder, **config.encoder_options)
        self.fusion = fusion(config, self.encoder)
        self.mid_stage = self.encoder.tuned_stage("mid") if config.tune_mid else None
        self.high_stage = self.encoder.tuned_stage("high") if config.tune_high else None
        self.decoder = self._new_decoder(config)
        label_kernel = circular_label_kernel(self.codec.num_bins, config.angle_label_sigma)
        self.register_buffer("label_kernel", label_kernel, persistent=False)
        self._text_cache: OrderedDict[tuple[bool, str], TextFeatures] = OrderedDict()
        self._model_token = object()  # tells this model's prepared encodings from another's

    @property
    def device(self) -> torch.device:
        return next(self.decoder.parameters()).device

    def set_training_options(self, **options) -> "GraspCLIP":
        """Change loss fields of the config (a run's ``model_options``, e.g. when fine-tuning a saved
        model); a target_weight, object_weight or category_weight > 0, or ground_skip, on a model without that head
        or gate (or mid_fag's block) adds a fresh one, tune_high a trainable copy of the encoder's mid -> high
        stages and tune_mid one of its low -> mid stages.
        ``decoding="preset"`` resets the codec's decode-only fields (maps.DECODE_FIELDS) to the
        preset's current values: they are not learned, so an older model may take newer ones.
        ``input_size`` feeds the same network another image size (``ModelConfig.resized``: maps and
        the codec's pixel lengths follow), after any ``decoding`` reset."""
        from dataclasses import replace

        from ..maps import DECODE_FIELDS
        from .config import PRESETS

        input_size = options.pop("input_size", None)
        if options.pop("decoding", None) == "preset":  # decode as the preset does today (chosen on validation)
            preset = PRESETS[self.config.preset]["codec"]
            options["codec"] = {**self.config.codec, **{k: preset[k] for k in DECODE_FIELDS}}
        self.config = replace(self.config, **options)  # validated again by __post_init__
        if input_size is not None and input_size != self.config.input_size:
            self.config = self.config.resized(input_size)
        self.codec = self.config.codec_obj
        if self.config.target_weight > 0 and self.decoder.target is None:
            self.decoder.target = nn.Conv2d(self.decoder.quality.in_channels, 1, 1).to(self.device)
        self.fusion.add_options(ground_skip=self.config.ground_skip, object_head=self.config.object_weight > 0,
                                mid_fag=self.config.mid_fag, category_classes=category_classes(self.config),
                                category_level=self.config.category_level)
        if self.config.tune_high and self.high_stage is None:  # starts as the frozen stages: no jump
            self.high_stage = self.encoder.tuned_stage("high").to(self.device)
        if self.config.tune_mid and self.mid_stage is None:
            self.mid_stage = self.encoder.tuned_stage("mid").to(self.device)
        kernel = circular_label_kernel(self.codec.num_bins, self.config.angle_label_sigma)
        self.label_kernel = None if kernel is None else kernel.to(self.device)
        return self

    @staticmethod
    def _new_decoder(config: ModelConfig) -> GraspDecoder:
        return GraspDecoder(config.stage_dims[1], config.decoder_dims, config.decoder_upsample,
                            config.codec_obj.num_bins, target_head=config.target_weight > 0)

    def replace_decoder(self, decoder_dims: Sequence[int] | None = None,
                        decoder_upsample: Sequence[int] | None = None) -> "GraspCLIP":
        """A new, untrained decoder of these block widths and upsampling factors (``ModelConfig.with_decoder``);
        the rest of the model keeps its weights. For fine-tuning a trained fusion under a smaller decoder."""
        self.config = self.config.with_decoder(decoder_dims, decoder_upsample)
        self.decoder = self._new_decoder(self.config).to(self.device)
        self._model_token = object()  # encodings prepared for the old network are not this one's
        return self

    def trainable_parameters(self) -> list[nn.Parameter]:
        tuned = tuple(m for m in (self.mid_stage, self.high_stage) if m is not None)
        modules = (self.fusion, self.decoder) + tuned
        return [p for m in modules for p in m.parameters()]

    def trainable_state_dict(self) -> dict[str, torch.Tensor]:
        return {k: v for k, v in self.state_dict().items() if not k.startswith(ENCODER_PREFIX)}

    # ---- encoders -------------------------------------------------------------------------
    def encode_visual(self, images: torch.Tensor, fast: bool = False) -> VisualFeatures:
        """``images`` (B, 3, H, W) in [0, 1] -> frozen visual features (no gradient). ``fast``: the
        encoder's inference form (``FrozenEncoder.encode_visual``), as ``encode_image`` and
        ``predict`` use; training's features come from the plain form."""
        return self.encoder.encode_visual(images.to(self.device), fast=fast)

    def encode_visual_for_fusion(self, images: torch.Tensor, fast: bool = False) -> VisualFeatures:
        """The features ``forward_features`` takes as they are (``high_tuned`` with tuned stages): the
        frozen ones, or with tune_high (and tune_mid) the frozen levels below the tuned stages (the
        encoder stops there where it can) and this model's tuned levels above them."""
        if self.high_stage is None:
            return self.encode_visual(images, fast=fast)
        levels = self.encoder.encode_until(images.to(self.device), "low" if self.mid_stage is not None else "mid",
                                           fast=fast)
        if levels is None:  # a backbone that cannot stop early: its upper levels are computed, then replaced
            visual = self.encode_visual(images, fast=fast)
            return self.tuned_features(visual.low, visual.mid, fast=fast)
        return self.tuned_features(levels[0], levels[1] if len(levels) > 1 else None, fast=fast)

    def encode_text(self, instructions: Sequence[str], fast: bool = False) -> TextFeatures:
        """Frozen text features, each instruction encoded once and kept in an LRU cache.

        Tokens are padded to the batch's longest instruction, not to the encoder's 77: padded
        positions are masked out of every attention, so trimming them changes nothing but the
        cost (and keeps a cached instruction ~20 KB instead of CLIP's 77 x 512 floats).
        ``fast``: the text encoder's inference form (``FrozenEncoder.encode_text``), as ``predict``
        uses; its rows are cached apart, so training's features stay the plain encoder's.
        """
        instructions = validate_instructions(instructions)
        missing = list(dict.fromkeys(t for t in instructions if (fast, t) not in self._text_cache))
        if missing:
            for text, row in zip(missing, self.encoder.encode_text(missing, fast=fast).rows()):
                self._text_cache[fast, text] = row
        rows = []
        for text in instructions:
            self._text_cache.move_to_end((fast, text))
            rows.append(self._text_cache[fast, text])
        while len(self._text_cache) > TEXT_CACHE_SIZE:
            self._text_cache.popitem(last=False)
        return TextFeatures.cat(rows).to(self.device)

    def clear_text_cache(self) -> None:
        self._text_cache.clear()

    # ---- network --------------------------------------------------------------------------
    def tuned_features(self, low: torch.Tensor, mid: torch.Tensor | None, fast: bool = False) -> VisualFeatures:
        """The features with the levels this model's tuned stages recompute from the frozen ones: the
        high level (tune_high), from a mid level that tune_mid recomputes from ``low`` (``mid`` may then
        be None). ``fast``: the stages' inference form (``TunedStage.forward``)."""
        if self.mid_stage is not None:
            mid = self.mid_stage(low, fast=fast)
        return VisualFeatures(low, mid, self.high_stage(mid, fast=fast))

    def forward_features(self, visual: VisualFeatures, text: TextFeatures,
                         grasp_pixels: torch.Tensor | None = None, high_tuned: bool = False,
                         angle_map: bool = True, prepared: dict[str, torch.Tensor] | None = None
                         ) -> dict[str, torch.Tensor]:
        """Fusion + decoder on (possibly cached) encoder outputs -> logits maps. ``grasp_pixels``
        (training): the angle head only there, as ``angle_rows`` (see ``GraspDecoder.forward``).
        ``high_tuned``: ``visual.high`` already went through the tuned stages (``predict`` on encodings).
        ``angle_map=False``: ``v_pred`` instead of the angle map (``GraspDecoder.forward``).
        ``prepared``: the fusion's text-free parts of ``visual`` (``TaskOrientedFusion.prepare``)."""
        if visual.batch_size != text.batch_size:
            raise GraspclipError(f"{visual.batch_size} images but {text.batch_size} instructions")
        if self.high_stage is not None and not high_tuned:  # the tuned stages replace the frozen high level
            visual = self.tuned_features(visual.low, visual.mid)
        fused = self.fusion(visual, text, prepared) if prepared else self.fusion(visual, text)
        out = self.decoder(fused["v_fag"], grasp_pixels, angle_map=angle_map)
        for head in (OBJECT_HEAD, CATEGORY_HEAD):  # training signals only: predict and export skip them
            if head in fused and self.training:
                out[head] = fused[head]
        return out

    def forward(self, images: torch.Tensor, instructions: Sequence[str]) -> dict[str, torch.Tensor]:
        """``images`` (B, 3, H, W) in [0, 1], one instruction each -> logits ``quality`` (B, 1, h, w),
        ``angle`` (B, num_bins, h, w), ``width`` (B, 1, h, w)."""
        return self.forward_features(self.encode_visual(images), self.encode_text(instructions))

    def loss(self, outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor]):
        """(total, parts): beta * BCE(quality) + gamma * BCE(angle) + BCE(width); see ``grasp_loss``."""
        for name in (*HEADS, TARGET_HEAD):
            if name in outputs and name in targets and outputs[name].shape != targets[name].shape:
                raise GraspclipError(f"target {name} has shape {tuple(targets[name].shape)}, "
                                     f"the model outputs {tuple(outputs[name].shape)}")
        for weight, head in (("target_weight", TARGET_HEAD), ("object_weight", OBJECT_HEAD),
                             ("category_weight", CATEGORY_HEAD)):
            if getattr(self.config, weight) > 0 and head in outputs and head not in targets:
                raise GraspclipError(f"this model trains a {head} head ({weight} > 0), but the batch has no "
                                     f"{head} masks (a dataset with instance and part masks is needed)")
        c = self.config
        return grasp_loss(outputs, targets, c.beta, c.gamma, c.angle_pos_weight, self.label_kernel, c.target_weight,
                          c.object_weight, c.rank_weight, c.category_weight)

    def encode_targets(self, grasps: Sequence[Sequence[Grasp]]) -> dict[str, torch.Tensor]:
        """Batched target maps (through this model's codec) for grasps in *input* pixels."""
        size = (self.config.input_size, self.config.input_size)
        maps = [self.codec.encode(g, size, (self.config.map_size, self.config.map_size)) for g in grasps]
        return {"quality": torch.from_numpy(np.stack([m["quality"] for m in maps]))[:, None].to(self.device),
                "angle": torch.from_numpy(np.stack([m["angle"] for m in maps])).to(self.device),
                "width": torch.from_numpy(np.stack([m["width"] for m in maps]))[:, None].to(self.device)}

    # ---- images in, grasps out ------------------------------------------------------------
    def preprocess(self, image) -> tuple[torch.Tensor, LetterboxTransform]:
        """An image (numpy / PIL) -> (3, S, S) float tensor in [0, 1] and its letterbox transform."""
        canvas, transform = letterbox(to_rgb_uint8(image), self.config.input_size)
        return torch.from_numpy(canvas).permute(2, 0, 1).float().div_(255.0), transform

    @torch.inference_mode()
    def encode_image(self, image) -> ImageEncoding:
        """An image's features, ready for many instructions (with tune_high, the tuned high level
        is computed here once, not per instruction)."""
        [encoding] = self._encode_images([image])
        return encoding

    def _encode_images(self, images: Sequence) -> list[ImageEncoding]:
        """ImageEncodings for a mix of images and encodings; the images go through the encoder as one
        batch, and with tune_high every encoding not yet tuned goes through the tuned stages as one batch."""
        raw = [i for i, im in enumerate(images) if not isinstance(im, ImageEncoding)]
        out = list(images)
        if raw:
            tensors, transforms = zip(*(self.preprocess(images[i]) for i in raw))
            visual = self.encode_visual_for_fusion(torch.stack(tensors), fast=True)
            tuned = self.high_stage is not None
            for row, (i, transform) in enumerate(zip(raw, transforms)):
                out[i] = ImageEncoding(visual[row], transform, high_tuned=tuned)
        for enc in out:
            if enc.transform.input_size != self.config.input_size:
                raise GraspclipError(f"image encoded at {enc.transform.input_size} px, this model takes "
                                     f"{self.config.input_size} px; encode it with this model")
            if enc.high_tuned and self.high_stage is None:
                raise GraspclipError("image encoded by a model with tuned encoder stages (tune_high), this model "
                                     "has none; encode it with this model")
        untuned = [i for i, enc in enumerate(out) if self.high_stage is not None and not enc.high_tuned]
        if untuned:
            frozen = VisualFeatures.cat([out[i].visual.to(self.device) for i in untuned])
            visual = self.tuned_features(frozen.low, frozen.mid, fast=True)
            for row, i in enumerate(untuned):
                out[i] = ImageEncoding(visual[row], out[i].transform, high_tuned=True)
        return out

    def _prepared(self, encodings: list[ImageEncoding]) -> dict[str, torch.Tensor] | None:
        """The fusion's text-free parts of a batch of encodings, computed for those that lack this
        model's (one batch) and kept on them, so a second instruction on an image skips them."""
        prepare = getattr(self.fusion, "prepare", None)  # a baseline's own fusion may have none
        if prepare is None:
            return None
        # This model's, at these weights: an optimizer step or load_state_dict bumps a version.
        token = (self._model_token, sum(p._version for p in self.fusion.parameters()))
        missing = [e for e in encodings if e.prepared is None or e.prepared[0] != token]
        if missing:
            parts = prepare(VisualFeatures.cat([e.visual.to(self.device) for e in missing]))
            for row, enc in enumerate(missing):
                enc.prepared = (token, {k: v[row:row + 1] for k, v in parts.items()})
            if len(missing) == len(encodings):  # a batch of new encodings (predict on images, eval): as computed
                return parts
        return {k: torch.cat([e.prepared[1][k] for e in encodings]) for k in encodings[0].prepared[1]}

    @torch.inference_mode()
    def predict(self, image, instruction: str, top_k: int = 1, return_maps: bool = False):
        """Grasps for ``instruction`` in ``image`` (or an ``ImageEncoding``), best first, in original
        image pixels, each with its smoothed quality as ``score``. ``return_maps=True`` also returns
        the probability maps (in the letterboxed input frame, at map resolution)."""
        [result] = self.predict_batch([image], [instruction], top_k=top_k, return_maps=return_maps)
        return result

    @torch.inference_mode()
    def predict_batch(self, images: Sequence, instructions: Sequence[str], top_k: int = 1,
                      return_maps: bool = False) -> list:
        if len(images) != len(instructions):
            raise GraspclipError(f"{len(images)} images but {len(instructions)} instructions")
        if top_k < 1:
            raise GraspclipError(f"top_k must be >= 1, got {top_k}")
        instructions = validate_instructions(instructions)  # before any image work
        encodings = self._encode_images(images)
        visual = VisualFeatures.cat([e.visual.to(self.device) for e in encodings])
        tuned = {"high_tuned": True} if self.high_stage is not None else {}  # subclasses may keep the older signature
        prepared = self._prepared(encodings)
        if prepared:
            tuned["prepared"] = prepared
        # Without maps the angle head runs only at the peaks decoding reads: its full map is 120
        # channels at map resolution, the largest tensor of a prediction.
        outputs = self.forward_features(visual, self.encode_text(instructions, fast=True), angle_map=return_maps,
                                        **tuned)
        quality = torch.sigmoid(outputs["quality"][:, 0]).cpu().numpy()
        width = torch.sigmoid(outputs["width"][:, 0]).cpu().numpy()
        if "angle" in outputs:
            angle = outputs["angle"].cpu().numpy()  # logits (the codec smooths their probabilities at the peaks)
        else:
            head = self.decoder.angle
            weight, bias = head.weight.flatten(1).detach().cpu().numpy(), head.bias.detach().cpu().numpy()
            angle = [AngleAtPeaks(v, weight, bias) for v in outputs["v_pred"].cpu().numpy()]
        target = torch.sigmoid(outputs[TARGET_HEAD][:, 0]).cpu().numpy() if TARGET_HEAD in outputs else None
        results = []
        for i, enc in enumerate(encodings):
            result = decode_grasps(self.codec, enc.transform, quality[i], angle[i], width[i], top_k, return_maps)
            if return_maps and target is not None:  # the auxiliary head's guess of the parts the instruction means
                result[1][TARGET_HEAD] = target[i]
            results.append(result)
        return results

    # ---- saving and loading ---------------------------------------------------------------
    def save_pretrained(self, directory) -> Path:
        """Write ``model.safetensors`` (trainable weights only) and ``config.json`` into ``directory``."""
        from .. import __version__

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        save_safetensors_atomic(self.trainable_state_dict(), directory / WEIGHTS_NAME,
                                {"format": "pt", "graspclip_version": __version__})
        write_text_atomic(directory / CONFIG_NAME, self.config.to_json())
        return directory

    @classmethod
    def from_pretrained(cls, directory=None, *, encoder: FrozenEncoder | None = None,
                        encoder_options: dict | None = None) -> "GraspCLIP":
        """Load a directory written by ``save_pretrained``; no argument: the shipped model.

        ``encoder_options`` override the saved ones (e.g. a local CLIP weights file on this machine).
        """
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        from .runtime import flush_denormals
        from .serialization import weights_error

        if directory is None:
            directory = shipped_model_dir()
            if not (directory / CONFIG_NAME).is_file():
                raise GraspclipError(f"no shipped model is installed (nothing in {directory}); "
                                     "pass the directory of a trained model to from_pretrained")
        directory = check_saved_model(directory)  # names a bad config.json or weights file, quickly
        for name in (CONFIG_NAME, WEIGHTS_NAME):
            if not (directory / name).is_file():
                raise GraspclipError(f"{directory} is not a saved GraspCLIP model: {name} is missing")
        config = ModelConfig.from_json((directory / CONFIG_NAME).read_text(encoding="utf-8"))
        if encoder_options:
            config.encoder_options = {**config.encoder_options, **encoder_options}
        model = cls(config, encoder=encoder)
        try:
            state = load_file(str(directory / WEIGHTS_NAME))
        except (SafetensorError, OSError) as exc:  # truncated or not safetensors: say which file
            raise GraspclipError(weights_error(directory / WEIGHTS_NAME, exc)) from None
        expected = set(model.trainable_state_dict())
        missing, unexpected = sorted(expected - set(state)), sorted(set(state) - expected)
        if missing or unexpected:
            raise GraspclipError(f"{directory / WEIGHTS_NAME} does not fit its config: missing {missing[:5]}, "
                                 f"unexpected {unexpected[:5]}")
        try:
            model.load_state_dict(state, strict=False)  # strict=False: the encoder is not in the file
        except RuntimeError as exc:
            raise GraspclipError(f"{directory / WEIGHTS_NAME} does not fit its config: {exc}") from exc
        flush_denormals()  # process-wide; trained weights are several times slower on CPU without it
        return model.eval()
