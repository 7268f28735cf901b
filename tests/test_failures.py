"""graspclip.failures: each failure mode is read from the masks at what the top-1 grasp holds, in a fixed order."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspclip.failures import MODES, NEAR_PX, FailureModes, classify, nearest_centre_distance
from graspclip.grasp import Grasp
from graspclip.ontology import load_ontology

ONT = load_ontology()
HANDLE, BLADE = ONT.parts.index("handle"), ONT.parts.index("blade")


def scene():
    """A 60 x 60 image: object 0 (a knife: handle left, blade right) and object 1 (a distractor)."""
    instance = np.full((60, 60), -1, np.int16)
    part = np.full((60, 60), -1, np.int16)
    instance[10:20, 5:45] = 0
    part[10:20, 5:25], part[10:20, 25:45] = HANDLE, BLADE
    instance[40:50, 5:45] = 1
    part[40:50, 5:45] = HANDLE
    meta = {"task": "cut", "kind": "object", "targets": [{"index": 0, "instance_id": "knife_00", "category": "knife"}]}
    gt = Grasp(15, 15, math.pi / 2, 10, 4)  # across the handle
    return instance, part, meta, [gt]


@pytest.mark.parametrize("pred, ok, mode", [
    (Grasp(15, 15, math.pi / 2, 10, 4), True, "success"),
    (None, False, "no_prediction"),
    (Grasp(30, 30, 0, 10, 4), False, "off_object"),
    (Grasp(15, 45, math.pi / 2, 10, 4), False, "wrong_object"),
    (Grasp(35, 15, math.pi / 2, 10, 4), False, "wrong_part"),  # the blade: cutting needs the handle
    (Grasp(15, 15, 0.0, 10, 4), False, "rectangle_angle"),  # right place, 90 deg off
    (Grasp(21, 15, math.pi / 2, 3, 2), False, "rectangle_offset"),  # on the handle, but overlaps too little
])
def test_each_mode_is_found(pred, ok, mode):
    instance, part, meta, gts = scene()
    assert classify(pred, gts, ok, meta, instance, part, ONT) == mode


def test_without_masks_the_place_is_unknown():
    _, _, meta, gts = scene()
    assert classify(Grasp(30, 30, 0, 10, 4), gts, False, meta, None, None, ONT) == "unknown"


def test_task_free_samples_accept_any_part_of_a_target():
    instance, part, meta, gts = scene()
    meta = {**meta, "task": None}
    assert classify(Grasp(35, 15, 0.0, 2, 2), gts, False, meta, instance, part, ONT) == "rectangle_offset"


def test_collected_shares_and_distances():
    f = FailureModes.collect(["success", "wrong_object", "wrong_object", "off_object"], [0.0, 30.0, None, 5.0])
    assert f.n == 4 and set(f.counts) == set(MODES)
    assert f.share("wrong_object") == 0.5 and f.share("rectangle_angle") == 0.0
    assert f.median_distance == 5.0 and f.near_share == pytest.approx(2 / 3)
    d = f.to_dict()
    assert d["counts"]["wrong_object"] == 2 and d["centre_distance_px"][f"within_{NEAR_PX:g}px"] == pytest.approx(0.6667)
    assert nearest_centre_distance(Grasp(0, 0, 0, 1, 1), [Grasp(3, 4, 0, 1, 1), Grasp(30, 0, 0, 1, 1)]) == 5.0


def test_a_grasp_across_a_ring_handle_holds_the_ring_not_the_table():
    """Scissors' loops: the centre is in the hole, the fingers close on the rim."""
    yy, xx = np.mgrid[:60, :60]
    r = np.hypot(yy - 30, xx - 30)
    instance = np.where((r >= 4) & (r <= 8), 0, -1).astype(np.int16)
    part = np.where(instance == 0, HANDLE, -1).astype(np.int16)
    meta = {"task": "cut", "kind": "object", "targets": [{"index": 1, "instance_id": "knife_00", "category": "knife"}]}
    gts = [Grasp(50, 50, 0, 10, 4)]
    assert classify(Grasp(30, 30, 0.3, 14, 4), gts, False, meta, instance, part, ONT) == "wrong_object"
    assert classify(Grasp(30, 30, 0.3, 6, 4), gts, False, meta, instance, part, ONT) == "off_object"  # jaws in the hole
