"""Checks every text encoder applies to instructions before tokenising them."""

from __future__ import annotations

import warnings
from typing import Sequence

from ..errors import GraspclipError

MAX_TOKENS = 77  # the paper's (and CLIP's) instruction length, special tokens included


def validate_instructions(instructions: Sequence[str]) -> list[str]:
    """The instructions as a list of non-blank strings, or a GraspclipError naming the bad one."""
    if isinstance(instructions, str):
        raise GraspclipError("instructions must be a list of strings, got a single string; wrap it in a list")
    items = list(instructions)
    if not items:
        raise GraspclipError("no instructions given")
    for i, text in enumerate(items):
        if not isinstance(text, str):
            raise GraspclipError(f"instruction {i} must be a string, got {type(text).__name__}")
        if not text.strip():
            raise GraspclipError(f"instruction {i} is empty; say what to grasp, e.g. 'pick up the mug'")
    return items


def warn_if_truncated(text: str, num_tokens: int, limit: int = MAX_TOKENS) -> None:
    """Warn (not fail) when an instruction is longer than the encoder's token limit."""
    if num_tokens > limit:
        shown = text if len(text) <= 60 else text[:57] + "..."
        warnings.warn(f"instruction {shown!r} has {num_tokens} tokens; only the first {limit} are used",
                      stacklevel=3)
