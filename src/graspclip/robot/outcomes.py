"""What one protocol made of a trial: cumulative stages, the first failure, and its cause.

A trial is judged under up to three protocols (:mod:`graspclip.robot.trial`): ``strict`` (the
paper's: the top grasp as predicted), ``stack`` (a robot stack: the metric's neighbourhood and
the top-k fallback, :mod:`graspclip.robot.search`) and ``retry`` (the stack's second try after
a lift that came up empty). Each gives an :class:`Outcome`. Causes are short fixed phrases, so
a report can group failures by stage and cause; the reason says the particulars.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..data.regions import sample_image
from .approach import FINGER_LIMIT, PALM_LIMIT
from .planner import PlanResult
from .transforms import project_to_image

STAGES = ("perc", "plan", "act")
NO_GRASP = "no grasp predicted"
NO_DEPTH = "no usable depth or view under the grasp"
HAND_ON = {FINGER_LIMIT: "a finger", PALM_LIMIT: "the palm"}
NOTHING_NEAR = "no feasible approach near any of the top-k grasps"
NOT_HELD = "nothing held after the lift"
OTHER_HELD = "another object held instead"
WRONG_PART_HELD = "held, but not by a part the task needs"


@dataclass
class Outcome:
    """One protocol's stages, cumulative as in Table II (a stage counts only after the earlier ones)."""

    perc: bool = False
    plan: bool = False
    act: bool = False
    failed_stage: str | None = None  # the first stage that failed; None for a success
    reason: str = ""
    cause: str = ""
    grasp: dict | None = None  # the rectangle judged and, where planned, executed (pixels)
    rank: int = 0  # which of the model's grasps it is (1 = the top one; 0 = none)
    searched: bool = False  # planned by the neighbourhood search (robot stack), not as predicted
    moved: bool = False  # a rectangle moved within the metric's neighbourhood, not the model's own
    grasps_tried: int = 0
    evaluated: int = 0  # approaches the neighbourhood search checked
    grasped_index: int | None = None  # the object the grasp lies on
    grasped_part: str | None = None
    opening: float | None = None  # of the plan (m)
    fingertip_z: float | None = None
    held: list[int] = field(default_factory=list)
    touched_parts: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.act

    def fail(self, stage: str, reason: str, cause: str) -> "Outcome":
        self.failed_stage, self.reason, self.cause = stage, reason, cause
        return self

    def to_dict(self) -> dict:
        d = asdict(self)
        d["touched_parts"] = {str(k): list(v) for k, v in self.touched_parts.items()}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Outcome":
        d = dict(d)
        d["touched_parts"] = {int(k): list(v) for k, v in d.get("touched_parts", {}).items()}
        return cls(**d)


def plan_cause(result: PlanResult, instance_seg: np.ndarray, calib, target: int | None) -> str:
    """Why a plan failed, with what the hand would land on: the seen point that stopped it,
    looked up in the instance segmentation (the target itself or a neighbour)."""
    who = HAND_ON.get(result.limit)
    if who is None or result.blocker is None:
        return NO_DEPTH
    uv, _ = project_to_image(np.asarray(result.blocker)[None], calib)
    hit = int(sample_image(instance_seg, uv, -1)[0])
    if hit < 0:
        return f"{who} lands on something unsegmented"
    return f"{who} lands on {'the target itself' if hit == target else 'a neighbour'}"


def judge_execution(held, touched_parts: dict, obj: int, categories: list[str], required: set[str]) -> tuple[str, str]:
    """(reason, cause) of a failed Act stage, or ("", "") when ``obj`` is held by a required part."""
    if obj not in held:
        others = [categories[i] for i in held]
        if others:
            return f"the {categories[obj]} is not held after the hold; it holds the {', '.join(others)} instead", \
                OTHER_HELD
        return f"the {categories[obj]} is not held after the hold", NOT_HELD
    if not required & set(touched_parts.get(obj, ())):
        return (f"held, but the fingers touch its {', '.join(touched_parts[obj])}, not the "
                f"{' or '.join(sorted(required))}"), WRONG_PART_HELD
    return "", ""
