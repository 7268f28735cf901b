"""Run an ONNX export with ONNX Runtime: images and instructions in, grasps out, no PyTorch.

    model = OnnxGraspModel.load("export/")
    grasps = model.predict(rgb, "use the knife to cut the apple", top_k=3)
    look = OnnxSecondLook.load("export/")           # an export made with `graspclip export --second-look`
    grasps = look.predict(model, rgb, "use the knife to cut the apple", top_k=3)

The pre- and post-processing are graspclip's torch-free core (``graspclip.inference``: letterbox,
and decoding through the model config's ``GraspMapCodec``), the very code ``GraspCLIP.predict``
runs, so a grasp comes back in the original image's pixels exactly as it returns it. ORT sessions
and the tokenizer (configured once, then only read) are safe to call from several threads.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import GraspclipError
from ..inference import LetterboxTransform, crops_at, decode_grasps, letterbox, sigmoid, to_rgb_uint8
from ..maps import GraspMapCodec
from ..reranking import Reranker, SecondLookConfig
from . import format as fmt


def _session(path: Path, threads: int | None):
    import onnxruntime as ort

    options = ort.SessionOptions()
    if threads:
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


@dataclass
class OnnxImageEncoding:
    """Visual features (low, mid, high) and the letterbox transform of one image."""

    visual: tuple[np.ndarray, np.ndarray, np.ndarray]
    transform: LetterboxTransform


class OnnxGraspModel:
    def __init__(self, directory: str | os.PathLike, threads: int | None = None):
        try:
            import onnxruntime  # noqa: F401 - named here, with tokenizers, if missing
            from tokenizers import Tokenizer
        except ImportError as exc:
            raise GraspclipError(f"running an ONNX export needs onnxruntime and tokenizers "
                                 f"(pip install 'graspclip[onnx]'): {exc}") from None
        self.directory = Path(directory)
        doc = fmt.read_config(self.directory)
        self.config = doc["model_config"]
        self.input_size = int(self.config["input_size"])
        self.map_size = int(self.config["map_size"])
        self.codec = GraspMapCodec.from_dict(self.config["codec"])
        self.max_tokens = int(doc["max_tokens"])
        self.sessions = {name: _session(self.directory / getattr(fmt, name.upper()), threads)
                         for name in ("visual", "text", "fusion")}
        self.tokenizer = Tokenizer.from_file(str(self.directory / fmt.TOKENIZER))
        self.tokenizer.no_padding()  # one instruction at a time: nothing to pad
        self.tokenizer.enable_truncation(max_length=self.max_tokens)

    @classmethod
    def load(cls, directory: str | os.PathLike, threads: int | None = None) -> "OnnxGraspModel":
        """``threads``: ORT intra-op threads (None: ONNX Runtime's default, one per core)."""
        return cls(directory, threads)

    # ---- encoders -------------------------------------------------------------------------------
    def encode_image(self, image) -> OnnxImageEncoding:
        canvas, transform = letterbox(to_rgb_uint8(image), self.input_size)
        x = (canvas.astype(np.float32) / 255.0).transpose(2, 0, 1)[None]
        low, mid, high = self.sessions["visual"].run(list(fmt.VISUAL_OUTPUTS), {"images": np.ascontiguousarray(x)})
        return OnnxImageEncoding((low, mid, high), transform)

    def encode_text(self, instruction: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(sentence (1, D), tokens (1, max_tokens, D) zero-padded, mask (1, max_tokens) bool)."""
        if not isinstance(instruction, str) or not instruction.strip():
            raise GraspclipError("the instruction is empty; say what to grasp, e.g. 'pick up the mug'")
        enc = self.tokenizer.encode(instruction)
        feeds = {"input_ids": enc.ids, "attention_mask": enc.attention_mask, "token_type_ids": enc.type_ids}
        feeds = {k: np.asarray([v], np.int64) for k, v in feeds.items()}
        sentence, tokens = self.sessions["text"].run(list(fmt.TEXT_OUTPUTS), feeds)
        n = tokens.shape[1]
        padded = np.zeros((1, self.max_tokens, tokens.shape[2]), np.float32)
        padded[:, :n] = tokens
        mask = np.zeros((1, self.max_tokens), bool)
        mask[:, :n] = True
        return sentence, padded, mask

    # ---- grasps ---------------------------------------------------------------------------------
    def predict(self, image, instruction: str, top_k: int = 1, return_maps: bool = False):
        """As ``GraspCLIP.predict``: grasps best first in original pixels (and the maps)."""
        if top_k < 1:
            raise GraspclipError(f"top_k must be >= 1, got {top_k}")
        enc = image if isinstance(image, OnnxImageEncoding) else self.encode_image(image)
        sentence, tokens, mask = self.encode_text(instruction)
        low, mid, high = enc.visual
        fusion = self.sessions["fusion"]
        quality, angle, width = fusion.run(list(fmt.FUSION_OUTPUTS), fmt.declared_feeds(fusion, {
            "low": low, "mid": mid, "high": high, "sentence": sentence, "tokens": tokens, "mask": mask}))
        return decode_grasps(self.codec, enc.transform, sigmoid(quality[0, 0]), angle[0], sigmoid(width[0, 0]),
                             top_k, return_maps)


class OnnxSecondLook(Reranker):
    """The second look of an export made with ``graspclip export --second-look`` (``second_look.onnx``):
    ``rerank`` and ``predict`` as ``SecondLook``'s, with an ``OnnxGraspModel``."""

    def __init__(self, directory: str | os.PathLike, threads: int | None = None):
        directory = Path(directory)
        doc = fmt.read_config(directory)
        if not doc.get("second_look"):
            raise GraspclipError(f"{directory}: this export has no second look; export the model with "
                                 "`graspclip export --second-look`")
        self.config = SecondLookConfig(**doc["second_look"])
        self.session = _session(directory / fmt.LOOK, threads)

    @classmethod
    def load(cls, directory: str | os.PathLike, threads: int | None = None) -> "OnnxSecondLook":
        return cls(directory, threads)

    def candidate_scores(self, model, rgb, instruction, head, side) -> np.ndarray:
        points = np.array([[g.x, g.y] for g in head], np.float32)
        crops = crops_at(rgb, points, side, self.config.crop_input).astype(np.float32).transpose(0, 3, 1, 2) / 255.0
        sentence = model.encode_text(instruction)[0]
        quality = np.array([[g.score for g in head]], np.float32)
        [scores] = self.session.run(list(fmt.LOOK_OUTPUTS), {"crops": np.ascontiguousarray(crops),
                                                             "sentence": sentence, "quality": quality})
        return scores[0]
