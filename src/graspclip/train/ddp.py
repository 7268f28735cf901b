"""Distributed data-parallel training under ``torchrun``: process group, device, DDP wrapping.

Launched by torchrun (``WORLD_SIZE`` > 1 in the environment) each process joins a process group:
NCCL with one GPU per process when training on CUDA, gloo on CPU. Only rank 0 writes run files;
the others wait at barriers where rank 0 does rank-0-only work (validation, checkpoints).
"""

from __future__ import annotations

import datetime
import inspect
import os
from dataclasses import dataclass
from typing import Sequence

import torch
import torch.distributed as dist
from torch import nn

from ..errors import GraspclipError

# Rank 0 validates and checkpoints while the others wait at a barrier; on CPU a validation can take
# many minutes, far beyond the default collective timeout's comfort, so allow hours.
COLLECTIVE_TIMEOUT = datetime.timedelta(hours=4)


@dataclass(frozen=True)
class DistInfo:
    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")
    owns_group: bool = False  # we created the process group (so we destroy it at the end)

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1


def pick_device(preference: str, local_rank: int = 0) -> torch.device:
    if preference == "cuda" and not torch.cuda.is_available():
        raise GraspclipError("--device cuda was asked for, but torch sees no CUDA GPU")
    if preference in ("auto", "cuda") and torch.cuda.is_available():
        return torch.device("cuda", local_rank)
    return torch.device("cpu")


def init_distributed(preference: str = "auto") -> DistInfo:
    """Join the torchrun process group if there is one; a single process otherwise."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return DistInfo(device=pick_device(preference))
    rank, local_rank = int(os.environ["RANK"]), int(os.environ.get("LOCAL_RANK", "0"))
    device = pick_device(preference, local_rank)
    if device.type == "cuda":
        torch.cuda.set_device(device)
    owns = not dist.is_initialized()
    if owns:
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo", timeout=COLLECTIVE_TIMEOUT)
    return DistInfo(rank, world, local_rank, device, owns)


def shutdown_distributed(info: DistInfo) -> None:
    if info.owns_group and dist.is_initialized():
        dist.destroy_process_group()


def barrier(info: DistInfo) -> None:
    if info.distributed:
        dist.barrier()


def mean_across_ranks(values: Sequence[float], info: DistInfo) -> list[float]:
    """The mean over ranks of each value (for logging the loss of the whole global batch)."""
    if not info.distributed:
        return list(values)
    t = torch.tensor(list(values), dtype=torch.float64, device=info.device)
    dist.all_reduce(t)
    return (t / info.world_size).tolist()


def any_rank(flag: bool, info: DistInfo) -> bool:
    """True on every rank when it is True on some rank (so all ranks stop at the same step)."""
    if not info.distributed:
        return flag
    t = torch.tensor([int(flag)], device=info.device)
    dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return bool(t.item())


def gather_tensor(t: torch.Tensor, info: DistInfo) -> list[torch.Tensor]:
    """Every rank's copy of a same-shaped tensor (e.g. the torch RNG state), in rank order."""
    if not info.distributed:
        return [t]
    local = t.to(info.device)
    out = [torch.empty_like(local) for _ in range(info.world_size)]
    dist.all_gather(out, local)
    return [o.cpu() for o in out]


class FeaturesForward(nn.Module):
    """Exposes ``model.forward_features`` as ``forward``: DDP synchronises gradients only through
    ``forward``, and training runs on cached features, not on images."""

    def __init__(self, model: nn.Module):
        super().__init__()
        self.model = model

    def forward(self, visual, text, grasp_pixels=None):
        if grasp_pixels is None:
            return self.model.forward_features(visual, text)
        return self.model.forward_features(visual, text, grasp_pixels=grasp_pixels)


def wrap_for_training(model: nn.Module, info: DistInfo) -> nn.Module:
    net = FeaturesForward(model)
    if not info.distributed:
        return net
    from torch.nn.parallel import DistributedDataParallel as DDP

    # No buffer sync each step: GraspCLIP's trainable blocks use GroupNorm, so its only buffers are
    # the frozen encoder's, identical on every rank; re-sending them every step would be waste.
    # static_graph: the same parameters take part in every step, which also lets ablations leave
    # some trainable parameters unused without DDP failing.
    device_ids = [info.device.index] if info.device.type == "cuda" else None
    # newer torch renamed the per-step buffer sync (the old name warns); older ones lack the new one
    no_buffer_sync = ({"forward_sync_buffers": False} if "forward_sync_buffers" in inspect.signature(DDP).parameters
                      else {"broadcast_buffers": False})
    return DDP(net, device_ids=device_ids, static_graph=True, **no_buffer_sync)
