"""Category specs: parameter ranges and choices as data, plus the builder that composes the parts."""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from .assembly import Assembly
from .categories import CATEGORY_PARTS, INSTANCE_COUNTS

LIBRARY_SEED = 20230308  # fixed: the library is the same on every machine and run

Params = dict[str, float | str]
Builder = Callable[[Params, Assembly], None]


@dataclass(frozen=True)
class CategorySpec:
    name: str
    ranges: Mapping[str, tuple[float, float]]  # continuous shape parameters (metres, ratios)
    choices: Mapping[str, tuple[str, ...]]  # discrete ones: styles, materials
    build: Builder

    @property
    def count(self) -> int:
        return INSTANCE_COUNTS[self.name]

    def sample(self) -> list[Params]:
        """Parameters for every instance, stratified so instances of a category differ.

        Each range is cut into ``count`` strata and instance k gets a random point of its own
        (shuffled) stratum; choices are dealt round-robin in a shuffled order.
        """
        rng = np.random.default_rng([LIBRARY_SEED, zlib.crc32(self.name.encode())])
        n = self.count
        out: list[Params] = [{} for _ in range(n)]
        for key in sorted(self.ranges):
            lo, hi = self.ranges[key]
            strata = rng.permutation(n)
            for k in range(n):
                out[k][key] = float(lo + (hi - lo) * (strata[k] + rng.uniform()) / n)
        for key in sorted(self.choices):
            options = self.choices[key]
            order = rng.permutation(max(n, len(options)))
            for k in range(n):
                out[k][key] = options[int(order[k]) % len(options)]
        return out


SPECS: dict[str, CategorySpec] = {}


def category(name: str, ranges: Mapping[str, tuple[float, float]],
             choices: Mapping[str, tuple[str, ...]] | None = None) -> Callable[[Builder], Builder]:
    """Register ``build`` as the builder of category ``name`` with its parameter ranges."""
    if name not in CATEGORY_PARTS:
        raise ValueError(f"{name!r} is not in the category table")
    for key, (lo, hi) in ranges.items():
        if not lo <= hi:
            raise ValueError(f"{name}.{key}: range ({lo}, {hi}) is empty")

    def register(build: Builder) -> Builder:
        SPECS[name] = CategorySpec(name, dict(ranges), dict(choices or {}), build)
        return build

    return register
