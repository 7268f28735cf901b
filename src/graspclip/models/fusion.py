"""Task-Oriented Fusion (TOF): the paper's COG and FAG blocks, composed into two up-sampling stages.

Both of the paper's blocks have the same shape: a *grounding* step at the current resolution
(COG: Hadamard product with the projected sentence; FAG: gated self-attention, cross-attention
to the words, FFN), then an *up-fusion* with the next finer visual map (upsample x2, concatenate,
conv, transposed conv x2). So a stage = grounding + up-fusion, and the ablations are choices of
grounding per stage, not separate networks:

    coarse stage: v_high (/32) + v_mid (/16) -> v_cog (/8)
    fine stage:   v_cog  (/8)  + v_low (/4)  -> v_fag (/2)

    fusion=("cog", "fag")  GraspCLIP (default)     ("cog", "cog")  COG-only (two COG stages)
    fusion=("fag",)        FAG-only: the coarse stage has no language ("none"), FAG at the fine one
    fusion=("fag", "cog")  reversed: FAG on v_high, COG on v_cog

Every configuration gives v_fag of the same shape.
"""

from __future__ import annotations

import math
import typing
from typing import Literal, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from ..errors import GraspclipError
from .features import TextFeatures, VisualFeatures

GROUNDING_KINDS = ("cog", "fag", "none")
NORM_GROUPS = 8  # GroupNorm, not BatchNorm: the paper trains with batch size 1
OBJECT_HEAD = "object"  # optional auxiliary head on v_cog: the target objects (training signal)
CATEGORY_HEAD = "category"  # optional auxiliary head: every object's category (training signal)
# Where it reads: v_high (/32, what the sentence gate reads), v_cog (/8, the coarse stage's output,
# with the /16 level fused in, what FAG's cross-attention to the words reads) or mid (the encoder's /16
# level, text-free, the coarse stage's skip: with tune_mid its tuned stages learn from the head).
CategoryLevel = Literal["high", "cog", "mid"]
CATEGORY_LEVELS: tuple[str, ...] = typing.get_args(CategoryLevel)
# The category head joins trained models, whose fine-tuning rates (5e-5) would move a fresh head's logits
# by ~0.1 in a thousand steps: it starts at zero (uniform, and no pull on the features until it has
# learned something) and its logits are scaled up, which under Adam is that much more rate for it alone.
CATEGORY_LOGIT_SCALE = 10.0
GATE_INIT = 0.0  # the paper's alpha: attention branches start switched off
# A FAG weight below this in magnitude cannot move a float32 feature: every path from the map or the
# words to the block's output multiplies through such weights (AffordanceAttention.gated_off_shift).
DEAD_WEIGHT = 1e-20


def group_norm(channels: int) -> nn.GroupNorm:
    return nn.GroupNorm(math.gcd(NORM_GROUPS, channels), channels)


def normalise_fusion(kinds: Sequence[str]) -> tuple[str, str]:
    """(coarse, fine) grounding kinds; a single kind is the fine stage after a language-free coarse one."""
    kinds = tuple(kinds)
    if len(kinds) == 1:
        kinds = ("none",) + kinds
    if len(kinds) != 2 or any(k not in GROUNDING_KINDS for k in kinds):
        raise GraspclipError(f"fusion must be one or two of {GROUNDING_KINDS}, e.g. ('cog', 'fag'); got {kinds}")
    return kinds


def text_norm(dim: int, enabled: bool) -> nn.Module:
    """LayerNorm on language features before their projection (``text_norm`` in the config).

    Why: MiniLM's sentence vector is L2-normalised (entries ~0.05), so with PyTorch's default
    init Linear(sentence) is ~0.04 and the COG product shrinks v_high ~25x next to the un-gated
    skip map it is concatenated with: the network learns graspness from the skip and ignores the
    language path. Normalised, the gate starts at unit scale whatever the encoder's magnitudes.
    """
    return nn.LayerNorm(dim) if enabled else nn.Identity()


class SentenceGate(nn.Module):
    """COG grounding: every location of ``x`` times Linear(sentence) (Hadamard product)."""

    def __init__(self, channels: int, sentence_dim: int, norm: bool = False):
        super().__init__()
        self.norm = text_norm(sentence_dim, norm)
        self.proj = nn.Linear(sentence_dim, channels)

    def forward(self, x: torch.Tensor, text: TextFeatures) -> torch.Tensor:
        return x * self.proj(self.norm(text.sentence))[:, :, None, None]


class SkipGate(SentenceGate):
    """Sentence gating of the coarse stage's skip map (``ground_skip``): skip x (1 + Linear(sentence)).

    Why: COG grounds at /32 (7 x 7 at 224 px), where the frozen features tell objects apart least
    well, and the /16 skip it is fused with carries no language. Zero-initialised, so the gate
    starts as the identity and a trained model may take it on without a jump.
    """

    def __init__(self, channels: int, sentence_dim: int, norm: bool = False):
        super().__init__(channels, sentence_dim, norm)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        nn.init.zeros_(self.proj.weight)
        nn.init.zeros_(self.proj.bias)

    def forward(self, x: torch.Tensor, text: TextFeatures) -> torch.Tensor:
        return x * (1.0 + self.proj(self.norm(text.sentence))[:, :, None, None])


class Attention(nn.Module):
    """Multi-head attention of queries ``x`` (B, N, C) over ``context`` (B, M, C).

    Written on ``F.scaled_dot_product_attention`` rather than ``nn.MultiheadAttention``: in eval
    mode the latter takes a fast path that materialises the N x N scores (28 x 28 map: 784^2 x
    heads) and rounds differently from its training path; SDPA's fused kernel does neither.
    """

    def __init__(self, channels: int, num_heads: int):
        super().__init__()
        self.num_heads = num_heads
        self.q = nn.Linear(channels, channels)
        self.kv = nn.Linear(channels, 2 * channels)
        self.out = nn.Linear(channels, channels)

    def forward(self, x: torch.Tensor, context: torch.Tensor, key_mask: torch.Tensor | None = None) -> torch.Tensor:
        """``key_mask`` (B, M) bool: True where ``context`` may be attended to."""
        b, n, c = x.shape
        heads = lambda t: t.unflatten(-1, (self.num_heads, -1)).transpose(1, 2)  # (B, heads, L, C / heads)
        k, v = self.kv(context).chunk(2, dim=-1)
        mask = None if key_mask is None else key_mask[:, None, None, :]
        y = F.scaled_dot_product_attention(heads(self.q(x)), heads(k), heads(v), attn_mask=mask)
        return self.out(y.transpose(1, 2).reshape(b, n, c))


class AffordanceAttention(nn.Module):
    """FAG grounding on the flattened map: self-attention, cross-attention to the projected
    words, FFN; each residual branch scaled by its own learnable alpha, initialised to 0, so the
    block starts as the identity and the model first learns from COG alone (the paper's
    remedy for unstable early attention training). Pre-norm keeps the identity path untouched.
    """

    def __init__(self, channels: int, token_dim: int, num_heads: int, ffn_ratio: int, norm: bool = False):
        super().__init__()
        self.word_norm = text_norm(token_dim, norm)
        self.word_proj = nn.Linear(token_dim, channels)  # l_word -> l~_word (T x C)
        self.norm_sa = nn.LayerNorm(channels)
        self.self_attn = Attention(channels, num_heads)
        self.norm_ca = nn.LayerNorm(channels)
        self.cross_attn = Attention(channels, num_heads)
        self.norm_ffn = nn.LayerNorm(channels)
        self.ffn = nn.Sequential(nn.Linear(channels, ffn_ratio * channels), nn.GELU(),
                                 nn.Linear(ffn_ratio * channels, channels))
        self.alpha_sa = nn.Parameter(torch.tensor(GATE_INIT))
        self.alpha_ca = nn.Parameter(torch.tensor(GATE_INIT))
        self.alpha_ffn = nn.Parameter(torch.tensor(GATE_INIT))

    def reset_parameters(self) -> None:
        """The gates only (its layers reset themselves): the block as it starts, the identity."""
        with torch.no_grad():
            for alpha in (self.alpha_sa, self.alpha_ca, self.alpha_ffn):
                alpha.fill_(GATE_INIT)

    def gates(self) -> dict[str, float]:
        return {"sa": self.alpha_sa.item(), "ca": self.alpha_ca.item(), "ffn": self.alpha_ffn.item()}

    def _output_biases(self) -> tuple[nn.Parameter, ...]:
        return (self.self_attn.out.bias, self.cross_attn.out.bias, self.ffn[2].bias)

    def largest_weight(self) -> float:
        """max |w| over every weight but the gates and the three branches' output biases: the weights
        every path from the map or the words to the block's output multiplies through."""
        kept = {id(p) for p in (self.alpha_sa, self.alpha_ca, self.alpha_ffn, *self._output_biases())}
        return max(float(p.detach().abs().max()) for p in self.parameters() if id(p) not in kept)

    def gated_off_shift(self) -> torch.Tensor | None:
        """The constant (C,) this block adds to every position, when every weight but the gates and the
        three branches' output biases is below ``DEAD_WEIGHT`` (what torch's Adam with weight decay left
        of every model trained with it: docs/training.md, Study 22); else None.

        Then the layer norms give ~0, the attentions average values of ~0, the FFN's GELU sees ~0, and
        each branch outputs its output bias: the block is x + sum(alpha * bias), to float32 precision,
        for any map and words. Prediction takes that form (no attention over the 40 x 40 map)."""
        key = tuple(p._version for p in self.parameters())
        cached = self.__dict__.get("_shift")
        if cached is None or cached[0] != key:
            shift = None
            if self.largest_weight() < DEAD_WEIGHT:
                with torch.no_grad():
                    shift = sum(a * bias for a, bias in zip((self.alpha_sa, self.alpha_ca, self.alpha_ffn),
                                                          self._output_biases())).detach().clone()
            cached = self.__dict__["_shift"] = (key, shift)
        return cached[1]

    def forward(self, x: torch.Tensor, text: TextFeatures) -> torch.Tensor:
        if not self.training:
            shift = self.gated_off_shift()
            if shift is not None:
                return x + shift[None, :, None, None]
        b, c, h, w = x.shape
        z = x.flatten(2).transpose(1, 2)  # (B, HW, C)
        q = self.norm_sa(z)
        z = z + self.alpha_sa * self.self_attn(q, q)
        words = self.word_proj(self.word_norm(text.tokens))
        q = self.norm_ca(z)  # queries from the self-attended map, keys and values from the words
        z = z + self.alpha_ca * self.cross_attn(q, words, key_mask=text.mask)
        z = z + self.alpha_ffn * self.ffn(self.norm_ffn(z))
        return z.transpose(1, 2).reshape(b, c, h, w)


class NoGrounding(nn.Module):
    """The language-free coarse stage of FAG-only."""

    def forward(self, x: torch.Tensor, text: TextFeatures) -> torch.Tensor:
        return x


class UpFuse(nn.Module):
    """Upsample ``x`` to ``skip``'s size, concatenate, 3x3 conv, then a x2 transposed conv."""

    def __init__(self, in_channels: int, skip_channels: int, out_channels: int):
        super().__init__()
        self.skip_channels = skip_channels
        self.conv = nn.Sequential(nn.Conv2d(in_channels + skip_channels, out_channels, 3, padding=1, bias=False),
                                  group_norm(out_channels), nn.ReLU(inplace=True))
        # kernel 4, stride 2, padding 1: exactly x2, and every output pixel sees two input taps
        # per axis (kernel 2 would tile the map into independent 2x2 blocks).
        self.up = nn.Sequential(nn.ConvTranspose2d(out_channels, out_channels, 4, stride=2, padding=1, bias=False),
                                group_norm(out_channels), nn.ReLU(inplace=True))

    def skip_part(self, skip: torch.Tensor) -> torch.Tensor:
        """The 3x3 conv's sum over the skip's channels alone. The conv is linear in its input, so
        conv(cat[x, skip]) = conv_x(x) + conv_skip(skip): a text-free skip's share is computed once
        per image (``TaskOrientedFusion.prepare``), not once per instruction."""
        return F.conv2d(skip, self.conv[0].weight[:, -self.skip_channels:], padding=1)

    def fuse(self, x: torch.Tensor, skip: torch.Tensor, skip_part: torch.Tensor | None = None) -> torch.Tensor:
        """Upsample, concatenate, 3x3 conv: the fused map at ``skip``'s resolution (with
        ``skip_part``, ``skip_part(skip)`` computed before: only x's channels are convolved here)."""
        x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
        if skip_part is None:
            return self.conv(torch.cat([x, skip], dim=1))
        y = F.conv2d(x, self.conv[0].weight[:, :-self.skip_channels], padding=1) + skip_part
        return self.conv[1:](y)

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        return self.up(self.fuse(x, skip))


class FusionStage(nn.Module):
    """grounding(x) -> up-fusion with the skip; optionally a second grounding of the fused map at the
    skip's resolution, before the x2 (``skip_grounding``: ``mid_fag``)."""

    def __init__(self, grounding: nn.Module, up: UpFuse, skip_gate: nn.Module | None = None,
                 skip_grounding: nn.Module | None = None):
        super().__init__()
        self.grounding = grounding
        self.up = up
        self.skip_gate = skip_gate
        self.skip_grounding = skip_grounding

    def forward(self, x: torch.Tensor, skip: torch.Tensor, text: TextFeatures,
                skip_part: torch.Tensor | None = None) -> torch.Tensor:
        """``skip_part``: ``up.skip_part(skip)``, computed before (``TaskOrientedFusion.prepare``)."""
        if self.skip_gate is not None:
            if skip_part is not None:
                raise GraspclipError("a stage whose skip the sentence gates has no text-free skip part")
            skip = self.skip_gate(skip, text)
        y = self.up.fuse(self.grounding(x, text), skip, skip_part)
        if self.skip_grounding is not None:
            y = self.skip_grounding(y, text)
        return self.up.up(y)


def make_grounding(kind: str, channels: int, sentence_dim: int, token_dim: int, num_heads: int,
                   ffn_ratio: int, text_norm: bool = False) -> nn.Module:
    if kind == "cog":
        return SentenceGate(channels, sentence_dim, text_norm)
    if kind == "fag":
        return AffordanceAttention(channels, token_dim, num_heads, ffn_ratio, text_norm)
    return NoGrounding()


class TaskOrientedFusion(nn.Module):
    """v_high, v_mid, v_low + language -> v_fag (stride 2). Returns every stage for inspection,
    and with ``object_head`` the logits of the target objects at v_cog's resolution (``OBJECT_HEAD``).

    ``ground_skip``: the sentence also gates the coarse stage's /16 skip (:class:`SkipGate`).
    ``mid_fag``: a FAG block (:class:`AffordanceAttention`, gates at 0: the identity at first) on the
    coarse stage's fused map at /16, where the frozen features tell categories apart far better than
    at /32 (docs/training.md, the linear probe), so the words meet the image where objects are known.
    ``object_head``: a 1 x 1 conv on v_cog, trained on the target objects' masks, so the coarse
    stage, where the language first meets the image, is told which object is meant (training
    signal only; off for the paper's models).
    ``category_classes`` > 0: a 1 x 1 conv on v_high, v_cog or the /16 level (``category_level``; ``CATEGORY_HEAD``),
    trained on every object's category, whatever the words, so the map the language reads there
    learns to tell look-alike tools apart (training signal only; off for the paper's models).
    """

    def __init__(self, fusion: Sequence[str], visual_channels: tuple[int, int, int], sentence_dim: int,
                 token_dim: int, high_dim: int, stage_dims: tuple[int, int], num_heads: int, ffn_ratio: int,
                 text_norm: bool = False, ground_skip: bool = False, object_head: bool = False,
                 mid_fag: bool = False, category_classes: int = 0, category_level: CategoryLevel = "high"):
        super().__init__()
        low_ch, mid_ch, high_ch = visual_channels
        coarse, fine = normalise_fusion(fusion)
        cog_dim, fag_dim = stage_dims
        # CLIPort's trainable conv at /32 (2048 -> 1024 for CLIP RN50): the paper's v_high.
        self.project_high = nn.Sequential(nn.Conv2d(high_ch, high_dim, 1, bias=False), group_norm(high_dim),
                                          nn.ReLU(inplace=True))
        lang = dict(sentence_dim=sentence_dim, token_dim=token_dim, num_heads=num_heads, ffn_ratio=ffn_ratio,
                    text_norm=text_norm)
        self.lang = lang  # what add_options needs to build a gate or block later
        self.coarse = FusionStage(make_grounding(coarse, high_dim, **lang), UpFuse(high_dim, mid_ch, cog_dim))
        self.fine = FusionStage(make_grounding(fine, cog_dim, **lang), UpFuse(cog_dim, low_ch, fag_dim))
        self.object_head = self.category_head = None
        self.category_level = category_level
        self.add_options(ground_skip=ground_skip, object_head=object_head, mid_fag=mid_fag,
                         category_classes=category_classes, category_level=category_level)

    def add_options(self, ground_skip: bool, object_head: bool, mid_fag: bool = False,
                    category_classes: int = 0, category_level: CategoryLevel = "high") -> None:
        """Add the optional modules that are asked for and missing (fresh, so a trained model can
        take them on); never removes one."""
        device = self.project_high[0].weight.device
        mid_ch = self.coarse.up.conv[0].in_channels - self.project_high[0].out_channels
        if ground_skip and self.coarse.skip_gate is None:
            self.coarse.skip_gate = SkipGate(mid_ch, self.lang["sentence_dim"], self.lang["text_norm"]).to(device)
        if object_head and self.object_head is None:
            self.object_head = nn.Conv2d(self.coarse.up.up[0].out_channels, 1, 1).to(device)
        if self.category_head is not None and category_level != self.category_level:
            raise GraspclipError(f"this model's category head reads v_{self.category_level}; it cannot move to "
                                 f"v_{category_level}")
        self.category_level = category_level
        if category_classes > 0 and self.category_head is None:
            width = {"high": self.project_high[0].out_channels, "cog": self.coarse.up.up[0].out_channels,
                     "mid": mid_ch}[category_level]
            self.category_head = nn.Conv2d(width, category_classes, 1).to(device)
            nn.init.zeros_(self.category_head.weight)
            nn.init.zeros_(self.category_head.bias)
        if mid_fag and self.coarse.skip_grounding is None:
            self.coarse.skip_grounding = make_grounding("fag", self.coarse.up.conv[0].out_channels,
                                                        **self.lang).to(device)

    def prepare(self, visual: VisualFeatures) -> dict[str, torch.Tensor]:
        """What fusion computes from the image alone, for many instructions on one image
        (``GraspCLIP.predict`` on an ``ImageEncoding``): v_high, and each stage's share of its
        up-fusion conv from the skip (``UpFuse.skip_part``) unless the sentence gates that skip."""
        parts = {"v_high": self.project_high(visual.high)}
        for name, stage, skip in (("coarse", self.coarse, visual.mid), ("fine", self.fine, visual.low)):
            if stage.skip_gate is None:
                parts[name] = stage.up.skip_part(skip)
        return parts

    def forward(self, visual: VisualFeatures, text: TextFeatures,
                prepared: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
        """``prepared``: ``prepare(visual)`` from before; the same result within float rounding."""
        prepared = prepared or {}
        v_high = prepared["v_high"] if "v_high" in prepared else self.project_high(visual.high)
        v_cog = self.coarse(v_high, visual.mid, text, prepared.get("coarse"))
        v_fag = self.fine(v_cog, visual.low, text, prepared.get("fine"))
        out = {"v_high": v_high, "v_cog": v_cog, "v_fag": v_fag}
        if self.object_head is not None:
            out[OBJECT_HEAD] = self.object_head(v_cog)
        if self.category_head is not None:
            read = {"high": v_high, "cog": v_cog, "mid": visual.mid}[self.category_level]
            out[CATEGORY_HEAD] = CATEGORY_LOGIT_SCALE * self.category_head(read)
        return out
