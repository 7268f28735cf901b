"""The instance library: every category's instances, built once, deterministically."""

from __future__ import annotations

import zlib
from functools import lru_cache

import numpy as np

from ..errors import GraspclipError
from . import families  # noqa: F401  (registers the category builders)
from .assembly import Assembly
from .categories import CATEGORY_PARTS
from .model import ToolInstance
from .registry import LIBRARY_SEED, SPECS


def instance_id(category: str, k: int) -> str:
    return f"{category}_{k:02d}"


def _build(category: str) -> list[ToolInstance]:
    spec = SPECS[category]
    out = []
    for k, params in enumerate(spec.sample()):
        iid = instance_id(category, k)
        a = Assembly(category, np.random.default_rng([LIBRARY_SEED, zlib.crc32(iid.encode())]))
        spec.build(params, a)
        out.append(a.finish(iid, params))
    return out


@lru_cache(maxsize=1)
def library() -> tuple[ToolInstance, ...]:
    """All instances, sorted by id; the same on every call and every machine."""
    insts = [inst for name in CATEGORY_PARTS if name in SPECS for inst in _build(name)]
    return tuple(sorted(insts, key=lambda i: i.instance_id))


@lru_cache(maxsize=1)
def _by_id() -> dict[str, ToolInstance]:
    return {inst.instance_id: inst for inst in library()}


def get_instance(iid: str) -> ToolInstance:
    """The instance with id ``f"{category}_{k:02d}"``; GraspclipError if there is none."""
    try:
        return _by_id()[iid]
    except KeyError:
        category = iid.rsplit("_", 1)[0]
        hint = (f"a {category} has ids {instance_id(category, 0)}..{instance_id(category, len(instances_of(category)) - 1)}"
                if category in SPECS else f"known categories: {', '.join(CATEGORY_PARTS)}")
        raise GraspclipError(f"unknown object instance id {iid!r}; {hint}") from None


def instances_of(category: str) -> tuple[ToolInstance, ...]:
    if category not in CATEGORY_PARTS:
        raise GraspclipError(f"unknown category {category!r}; known: {', '.join(CATEGORY_PARTS)}")
    return tuple(i for i in library() if i.category == category)
