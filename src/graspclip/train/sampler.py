"""A shuffling, sharding sampler whose position can be restored, for exact resume; and the
mixing of a second dataset into every epoch.

The order of epoch ``e`` is a permutation drawn from ``seed + e`` alone (as torch's
DistributedSampler does), padded by repetition to a multiple of the world size and dealt out
round-robin, so each rank sees ``ceil(n / world)`` samples. Because the order is a pure function of
(seed, epoch), the sampler's whole state is (epoch, samples already taken): no generator to save,
and a resumed run skips the consumed samples without loading them.

:class:`MixedDataset` keeps that property when fine-tuning mixes generated samples into imported
ones: which generated sample sits at index ``i`` of epoch ``e`` is itself a pure function of
(seed, e, i), so the sampler above shuffles the mixture and a resume is still exact.
"""

from __future__ import annotations

import math
from typing import Iterator

import numpy as np
import torch
from torch.utils.data import ConcatDataset, Dataset, Sampler

from ..errors import GraspclipError

MIX_STREAM = 31  # random stream under the run seed for the mixed-in samples (cf. train.loop.LOADER_STREAM)
MIXED_IN = "mixed_in"  # meta key: True for an item of the mixed-in dataset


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


def mix_count(n_primary: int, ratio: float) -> int:
    """Mixed-in samples per epoch so that they are ``ratio`` of it: round(n R / (1 - R))."""
    if not 0.0 <= ratio < 1.0:
        raise GraspclipError(f"the mix ratio must be in [0, 1), got {ratio!r}")
    return int(round(n_primary * ratio / (1.0 - ratio)))


class MixedDataset(ConcatDataset):
    """Every item of ``primary`` each epoch, plus :func:`mix_count` items of ``extra``.

    Index ``i < len(primary)`` is ``primary[i]``; the rest are taken from an endless, seeded
    stream of permutations of ``extra`` (permutation ``k`` drawn from (seed, MIX_STREAM, k)),
    epoch ``e`` taking its positions ``e*M .. (e+1)*M - 1``: every extra sample is used once before
    any is used again, and each epoch sees new ones. ``set_epoch`` reaches both datasets (their
    instructions and augmentations). Items carry ``meta["mixed_in"]``.
    """

    def __init__(self, primary: Dataset, extra: Dataset, ratio: float, seed: int = 0) -> None:
        super().__init__([primary, extra])
        self.primary, self.extra, self.ratio, self.seed = primary, extra, float(ratio), int(seed)
        self.per_epoch = mix_count(len(primary), self.ratio)
        if self.per_epoch and len(extra) == 0:
            raise GraspclipError("the dataset to mix in has no training samples")
        self.epoch = 0
        self._permutations: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.primary) + self.per_epoch

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)
        for d in (self.primary, self.extra):
            if hasattr(d, "set_epoch"):
                d.set_epoch(epoch)
        if self.per_epoch:  # keep only the permutations this epoch's positions fall in
            first = self.epoch * self.per_epoch // len(self.extra)
            self._permutations = {k: v for k, v in self._permutations.items() if k >= first}

    def _permutation(self, k: int) -> np.ndarray:
        if k not in self._permutations:
            self._permutations[k] = np.random.default_rng([self.seed, MIX_STREAM, k]).permutation(len(self.extra))
        return self._permutations[k]

    def locate(self, index: int, epoch: int | None = None) -> tuple[bool, int]:
        """(mixed in?, index into primary or extra) of item ``index`` in ``epoch`` (default the current)."""
        if not 0 <= index < len(self):
            raise IndexError(f"index {index} is outside the mixed dataset's {len(self)} items")
        n = len(self.primary)
        if index < n:
            return False, index
        position = (self.epoch if epoch is None else epoch) * self.per_epoch + (index - n)
        k, j = divmod(position, len(self.extra))
        return True, int(self._permutation(k)[j])

    def __getitem__(self, index: int) -> dict:
        if index < 0:
            index += len(self)
        mixed, j = self.locate(index)
        item = (self.extra if mixed else self.primary)[j]
        return {**item, "meta": {**item["meta"], MIXED_IN: mixed}}
