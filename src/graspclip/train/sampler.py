"""A shuffling, sharding sampler whose position can be restored, for exact resume.

The order of epoch ``e`` is a permutation drawn from ``seed + e`` alone (as torch's
DistributedSampler does), padded by repetition to a multiple of the world size and dealt out
round-robin, so each rank sees ``ceil(n / world)`` samples. Because the order is a pure function of
(seed, epoch), the sampler's whole state is (epoch, samples already taken): no generator to save,
and a resumed run skips the consumed samples without loading them.
"""

from __future__ import annotations

import math
from typing import Iterator

import torch
from torch.utils.data import Sampler


class ResumableSampler(Sampler[int]):
    def __init__(self, num_items: int, seed: int = 0, rank: int = 0, world_size: int = 1, shuffle: bool = True):
        if num_items < 1:
            raise ValueError("cannot sample from an empty dataset")
        if not 0 <= rank < world_size:
            raise ValueError(f"rank {rank} is outside world size {world_size}")
        self.num_items, self.seed, self.rank, self.world_size, self.shuffle = num_items, seed, rank, world_size, shuffle
        self.per_rank = math.ceil(num_items / world_size)
        self.epoch = 0
        self.start = 0

    def set_epoch(self, epoch: int, start: int = 0) -> None:
        """Sample epoch ``epoch``, skipping its first ``start`` samples of this rank."""
        if not 0 <= start <= self.per_rank:
            raise ValueError(f"start {start} is outside the epoch's {self.per_rank} samples")
        self.epoch, self.start = epoch, start

    def epoch_order(self, epoch: int) -> list[int]:
        """This rank's full order for ``epoch``."""
        if self.shuffle:
            g = torch.Generator().manual_seed(self.seed + epoch)
            order = torch.randperm(self.num_items, generator=g).tolist()
        else:
            order = list(range(self.num_items))
        total = self.per_rank * self.world_size
        order = (order * math.ceil(total / len(order)))[:total]  # pad so every rank gets equally many
        return order[self.rank::self.world_size]

    def __iter__(self) -> Iterator[int]:
        return iter(self.epoch_order(self.epoch)[self.start:])

    def __len__(self) -> int:
        return self.per_rank - self.start
