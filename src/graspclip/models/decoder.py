"""Decoder: three bottleneck blocks up to v_pred, three 1x1 heads, and the paper's loss.

Block = CLIPort's ConvBlock + IdentityBlock (ResNet bottlenecks: 1x1 -> 3x3 -> 1x1 plus a
projected, then identity, residual), then a bilinear x``factor`` upsample. Unlike CLIPort's
(whose 3x3 is as wide as the block), the 3x3 runs at half the width, as a ResNet bottleneck
does: at map resolution these blocks are the decoder's cost (measured: 15 of the 36 ms of a
cpu-preset prediction on a cached image, with full-width 3x3 convs). The paper gives
v_fag at stride 2 and v_pred at the input resolution, so its three blocks upsample (2, 1, 1) in
total x2 (its "640 x 640" v_pred is for a 640-px input); the factors are configuration.
"""

from __future__ import annotations

import math
from typing import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from ..maps import circular_kernel
from .fusion import CATEGORY_HEAD, OBJECT_HEAD, group_norm

HEADS = ("quality", "angle", "width")
TARGET_HEAD = "target"  # optional auxiliary head: the pixels of the parts the instruction means (training signal)
# Initial head biases at a plausible background rate (as RetinaNet does), so early training is
# not spent learning that almost no pixel is a grasp centre and almost no bin is its angle.
QUALITY_PRIOR = 0.01
BOTTLENECK_REDUCTION = 2  # width of a bottleneck's 3x3 conv = block width / this


def _prior_bias(p: float) -> float:
    return -math.log((1 - p) / p)


class Bottleneck(nn.Module):
    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        c, mid = out_channels, max(1, out_channels // BOTTLENECK_REDUCTION)
        self.body = nn.Sequential(
            nn.Conv2d(in_channels, mid, 1, bias=False), group_norm(mid), nn.ReLU(inplace=True),
            nn.Conv2d(mid, mid, 3, padding=1, bias=False), group_norm(mid), nn.ReLU(inplace=True),
            nn.Conv2d(mid, c, 1, bias=False), group_norm(c))
        self.shortcut = nn.Identity() if in_channels == out_channels else nn.Sequential(
            nn.Conv2d(in_channels, c, 1, bias=False), group_norm(c))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.body(x) + self.shortcut(x))


class DecoderBlock(nn.Sequential):
    def __init__(self, in_channels: int, out_channels: int, factor: int):
        layers = [Bottleneck(in_channels, out_channels), Bottleneck(out_channels, out_channels)]
        if factor > 1:
            layers.append(nn.Upsample(scale_factor=factor, mode="bilinear", align_corners=False))
        super().__init__(*layers)


class GraspDecoder(nn.Module):
    """v_fag -> v_pred -> logits ``quality`` (B,1,h,w), ``angle`` (B,num_bins,h,w), ``width`` (B,1,h,w)."""

    def __init__(self, in_channels: int, dims: Sequence[int], upsample: Sequence[int], num_bins: int,
                 target_head: bool = False):
        super().__init__()
        chans = [in_channels, *dims]
        self.body = nn.Sequential(*[DecoderBlock(a, b, f) for a, b, f in zip(chans, chans[1:], upsample)])
        self.quality = nn.Conv2d(dims[-1], 1, 1)
        self.angle = nn.Conv2d(dims[-1], num_bins, 1)
        self.width = nn.Conv2d(dims[-1], 1, 1)
        self.target = nn.Conv2d(dims[-1], 1, 1) if target_head else None
        nn.init.constant_(self.quality.bias, _prior_bias(QUALITY_PRIOR))
        nn.init.constant_(self.angle.bias, _prior_bias(1.0 / num_bins))

    def forward(self, v_fag: torch.Tensor, grasp_pixels: torch.Tensor | None = None,
                angle_map: bool = True) -> dict[str, torch.Tensor]:
        """``grasp_pixels`` (B, h, w) bool, in training: the angle head runs only there and returns
        ``angle_rows`` (N, num_bins) instead of the ``angle`` map. The loss reads no other pixel of
        it, and the full map is num_bins channels at map resolution: the largest tensor of a step.
        ``angle_map=False`` (prediction without maps): no angle head at all, but ``v_pred`` (B, C, h, w)
        for it to run at the few peaks decoding reads (``inference.AngleAtPeaks``), and no target head."""
        v_pred = self.body(v_fag)
        out = {"quality": self.quality(v_pred), "width": self.width(v_pred)}
        if grasp_pixels is None and not angle_map:
            out["v_pred"] = v_pred
        elif grasp_pixels is None:
            out["angle"] = self.angle(v_pred)
        else:
            out["angle_rows"] = self.angle_rows(v_pred, grasp_pixels)
            out["v_pred"] = v_pred  # for a teacher's targets at other pixels (train.distill)
        if self.target is not None and (angle_map or grasp_pixels is not None):  # not for a prediction without maps
            out[TARGET_HEAD] = self.target(v_pred)
        return out

    def angle_rows(self, v_pred: torch.Tensor, pixels: torch.Tensor) -> torch.Tensor:
        """The angle logits (N, num_bins) at the ``pixels`` (B, h, w) bool of ``v_pred`` (B, C, h, w)."""
        return F.linear(v_pred.permute(0, 2, 3, 1)[pixels], self.angle.weight.flatten(1), self.angle.bias)


def circular_label_kernel(num_bins: int, sigma: float) -> torch.Tensor | None:
    """Circular smooth labels: the codec's circular kernel (peak 1) as a tensor; None for sigma 0
    (one-hot labels, the paper's)."""
    if sigma <= 0:
        return None
    return torch.from_numpy(circular_kernel(num_bins, sigma)).float()


def angle_rows_target(targets: dict[str, torch.Tensor], grasp: torch.Tensor, num_bins: int) -> torch.Tensor:
    """The angle target at the grasp pixels (N, num_bins), from a dense ``angle`` map or the
    codec's sparse ``angle_index`` rows (pixel of the flattened (B, h, w) batch, bin)."""
    if "angle" in targets:
        return targets["angle"].permute(0, 2, 3, 1)[grasp]
    index = targets["angle_index"].long()
    row_of = grasp.flatten().long().cumsum(0) - 1  # pixel -> its row among the grasp pixels
    rows = torch.zeros(int(grasp.sum()), num_bins, dtype=torch.float32, device=grasp.device)
    rows[row_of[index[:, 0]], index[:, 1]] = 1.0
    return rows


def rank_loss(q_logit: torch.Tensor, q_target: torch.Tensor) -> torch.Tensor:
    """Spatial cross-entropy of the quality map: -log of the softmax mass (over every pixel of an
    image) on its grasp pixels (quality target > 0), averaged over the images that have any.

    The per-pixel BCE scores each pixel alone, but the top-1 grasp is the map's argmax: a wrong
    object's peak only loses if it is lower than every right one. This term makes the pixels compete,
    as CLIPort trains its pick map; any grasp pixel may take the mass (either of two forks)."""
    logp = F.log_softmax(q_logit.flatten(1).float(), dim=1)
    pos = q_target.flatten(1) > 0
    has = pos.any(dim=1)
    if not has.any():
        return q_logit.sum() * 0.0
    mass = torch.logsumexp(logp.masked_fill(~pos, float("-inf")), dim=1)
    return -mass[has].mean()


def category_loss(logit: torch.Tensor, category: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of the category head (B, C, h, w) against map-size category labels (B, H, W)
    (-1: no object), area-averaged to the head's cells: each cell's target is the share of its
    object pixels in each category, and a cell counts by its share of object pixels, so the
    background costs nothing and a cell half on a knife counts half."""
    classes = logit.shape[1]
    onehot = F.one_hot(category.clamp(min=-1) + 1, classes + 1).permute(0, 3, 1, 2).to(logit.dtype)
    share = F.adaptive_avg_pool2d(onehot, logit.shape[-2:])[:, 1:]  # (B, C, h, w), background dropped
    weight = share.sum(dim=1)  # (B, h, w): the cell's share on some object
    if not bool((weight > 0).any()):
        return logit.sum() * 0.0
    return -(share * F.log_softmax(logit, dim=1)).sum() / weight.sum()


def grasp_pixel_terms(a_logit: torch.Tensor, a_target: torch.Tensor, w_logit: torch.Tensor, w_target: torch.Tensor,
                      count: torch.Tensor, angle_pos_weight: float) -> tuple[torch.Tensor, torch.Tensor]:
    """The angle and width BCE terms at N grasp pixels, each summed and divided by ``count``: the angle's
    averaged over its bins, its positive bins weighted by ``angle_pos_weight`` (``grasp_loss`` says why).
    The label loss and a teacher's (``train.distill``) share them."""
    pos_weight = torch.tensor(angle_pos_weight, dtype=a_logit.dtype, device=a_logit.device)
    ori = F.binary_cross_entropy_with_logits(a_logit, a_target, pos_weight=pos_weight,
                                             reduction="none").mean(dim=1).sum() / count
    width = F.binary_cross_entropy_with_logits(w_logit, w_target, reduction="sum") / count
    return ori, width


def grasp_loss(outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor], beta: float, gamma: float,
               angle_pos_weight: float, label_kernel: torch.Tensor | None = None,
               target_weight: float = 0.0, object_weight: float = 0.0,
               rank_weight: float = 0.0, category_weight: float = 0.0) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """beta * BCE(quality) + gamma * BCE(angle) + BCE(width), all on logits
    (+ ``target_weight`` * BCE(target) with the auxiliary target head).

    Quality: BCE over every pixel, as the paper states.

    Angle and width: BCE averaged over the grasp pixels only (quality target > 0); the angle
    BCE covers all bins there, its positive bins weighted by ``angle_pos_weight``. Why: both maps
    are only ever read at a quality peak (the codec's decode), and elsewhere their targets are
    zeros that mean "no grasp", not "angle none" or "width 0". Averaged over every pixel, those
    zeros outweigh the few grasp pixels by ~50:1 and teach the heads to answer 0 at the grasps
    too: in a measured overfitting run the decoded widths stayed at 1-2 px for a 23-px target
    for 100+ steps. Weighting each grasp pixel's right angle bin by about ten makes it count
    against its 119 wrong ones (ten learned fastest of 1, 10 and 119 on that run).

    ``label_kernel`` (:func:`circular_label_kernel`) turns the one-hot angle labels into circular
    smooth labels (as in rotated-object detection): a bin next to the right one is nearly right,
    which one-hot BCE does not say; where several grasps overlap, the labels' maximum.

    Target: BCE over every pixel against the mask of the parts the instruction means
    (:func:`graspclip.data.regions.target_part_mask`), a dense which-object-and-part signal.

    Object (``object_weight``): BCE over every pixel of the coarse-stage head against the share of
    each of its cells on a target object (the map-size mask, area-averaged to the head's size).

    Rank (``rank_weight``): :func:`rank_loss` on the quality logits.

    Category (``category_weight``): :func:`category_loss` on the category head (v_high, v_cog or the /16 level).
    """
    q_logit, q_target = outputs["quality"], targets["quality"]
    loc = F.binary_cross_entropy_with_logits(q_logit, q_target)
    grasp = q_target[:, 0] > 0  # (B, h, w)
    count = grasp.sum().clamp(min=1)  # a batch without grasps: angle and width cost 0 (not NaN)
    at_grasps = lambda t: t.permute(0, 2, 3, 1)[grasp]  # (N, C)
    a_logit = outputs["angle_rows"] if "angle_rows" in outputs else at_grasps(outputs["angle"])
    a_target = angle_rows_target(targets, grasp, a_logit.shape[1]).to(a_logit.dtype)
    if label_kernel is not None and len(a_target):
        a_target = (a_target @ label_kernel.to(a_target)).clamp(max=1.0)
    ori, width = grasp_pixel_terms(a_logit, a_target, at_grasps(outputs["width"]), at_grasps(targets["width"]),
                                   count, angle_pos_weight)
    total = beta * loc + gamma * ori + width
    parts = {"quality": loc.detach(), "angle": ori.detach(), "width": width.detach()}
    if target_weight > 0 and TARGET_HEAD in outputs:
        tgt = F.binary_cross_entropy_with_logits(outputs[TARGET_HEAD], targets[TARGET_HEAD])
        total = total + target_weight * tgt
        parts[TARGET_HEAD] = tgt.detach()
    if object_weight > 0 and OBJECT_HEAD in outputs:
        logit = outputs[OBJECT_HEAD]
        obj = F.binary_cross_entropy_with_logits(logit, F.adaptive_avg_pool2d(targets[OBJECT_HEAD], logit.shape[-2:]))
        total = total + object_weight * obj
        parts[OBJECT_HEAD] = obj.detach()
    if category_weight > 0 and CATEGORY_HEAD in outputs:
        cat = category_loss(outputs[CATEGORY_HEAD], targets[CATEGORY_HEAD])
        total = total + category_weight * cat
        parts[CATEGORY_HEAD] = cat.detach()
    if rank_weight > 0:
        rank = rank_loss(q_logit, q_target)
        total = total + rank_weight * rank
        parts["rank"] = rank.detach()
    return total, parts
