"""The Table-II-like report (cumulative counts, files) and the `graspclip sim` command."""

from __future__ import annotations

import csv
import json
import os

import pytest

from graspclip.robot.outcomes import NOT_HELD, NOTHING_NEAR, Outcome
from graspclip.robot.report import CSV_COLUMNS, causes, format_markdown, summarize, write_report
from graspclip.robot.trial import TrialResult, setting_name


def _outcome(perc: bool, plan: bool, act: bool, cause: str = "some cause", **kw) -> Outcome:
    stage = next((s for s, ok in (("perc", perc), ("plan", plan), ("act", act)) if not ok), None)
    return Outcome(perc, plan, act, stage, "because" if stage else "", cause if stage else "", **kw)


def _result(setting: str, perc: bool, plan: bool, act: bool, stack: Outcome | None = None,
            retry: Outcome | None = None) -> TrialResult:
    strict = _outcome(perc, plan, act)
    return TrialResult(setting, 0, ["knife_00"], 0, "knife", "cut", "cut with the knife", False, strict=strict,
                       stack=stack if stack is not None else strict, retry=retry)


def test_setting_names_follow_the_paper():
    assert [setting_name(*s) for s in ((1, "light"), (2, "light"), (4, "light"), (4, "heavy"), (3, "heavy"))] == \
        ["n1", "n2", "n4-light", "n4-heavy", "n3-heavy"]


def test_counts_are_cumulative_and_ordered_like_table_ii(tmp_path):
    results = ([_result("n4-heavy", True, True, True)] +
               [_result("n1", True, True, True)] * 3 + [_result("n1", True, False, False),
                                                         _result("n1", False, True, True)])  # Act without Perc: no
    rows = summarize(results)
    assert [r.setting for r in rows] == ["n1", "n4-heavy"]
    n1 = rows[0]
    assert (n1.trials, n1.strict.perc, n1.strict.plan, n1.strict.act) == (5, 4, 3, 3)
    assert n1.success == pytest.approx(0.6)
    paths = write_report(tmp_path / "out", results, "oracle", 7)
    with open(paths["csv"]) as f:
        table = list(csv.reader(f))
    assert tuple(table[0]) == CSV_COLUMNS and table[1][:6] == ["n1", "5", "4", "3", "3", "0.6000"]
    md = paths["md"].read_text()
    assert "| n1 | 4/5 | 3/5 | 3/5 | 60 % [23, 88] |" in md and "95 % (19/19/19 of 20)" in md
    assert len(paths["trials"].read_text().splitlines()) == 6
    umask = os.umask(0)
    os.umask(umask)
    assert all(p.stat().st_mode & 0o777 == 0o666 & ~umask for p in paths.values())  # ordinary files, not 0600
    assert "seed 7" in format_markdown(rows, "oracle", 7)


def test_protocols_are_counted_side_by_side_never_mixed(tmp_path):
    rescued = _outcome(True, True, True, rank=2, searched=True, moved=True, grasps_tried=2)
    empty = _outcome(True, True, False, NOT_HELD, grasps_tried=1)
    results = [_result("n1", True, False, False, stack=rescued),  # strict plan failure the stack plans
               _result("n1", True, True, False, stack=empty, retry=_outcome(True, True, True)),  # 2nd try works
               _result("n1", True, False, False, stack=_outcome(True, False, False, NOTHING_NEAR, grasps_tried=5)),
               _result("n1", True, True, True)]
    [row] = summarize(results)
    assert (row.strict.perc, row.strict.plan, row.strict.act) == (4, 2, 1)  # strict: the second try is not in it
    assert (row.stack.perc, row.stack.plan, row.stack.act) == (4, 3, 2)
    assert row.stack_grasps_tried == pytest.approx((2 + 1 + 5 + 0) / 4) and row.stack_searched == row.stack_moved == 1
    assert (row.second_tries, row.second_try_act, row.with_second_try) == (1, 1, 3)
    grouped = causes(results, "stack")
    assert grouped == {("plan", NOTHING_NEAR): {"n1": 1}, ("act", NOT_HELD): {"n1": 1}}
    assert list(grouped) == [("plan", NOTHING_NEAR), ("act", NOT_HELD)]  # in stage order
    paths = write_report(tmp_path, results, "m", 0, media={"n1": [("success, seed 0", "sim_media/n1-success.gif")]},
                         command="graspclip sim --model m")
    row_csv = list(csv.DictReader(open(paths["csv"])))[0]
    assert (row_csv["success"], row_csv["stack_success"], row_csv["with_second_try_success"]) == \
        ("0.2500", "0.5000", "0.7500")
    md = paths["md"].read_text()
    assert "graspclip sim --model m" in md and "![n1: success, seed 0](sim_media/n1-success.gif)" in md
    assert f"| plan | {NOTHING_NEAR} | 1 |" in md and "| n1 | 1 | 1 | 3/4: 75 % [30, 95] |" in md
    assert "| n1 | 2/4 (50 %) | 1/2 (50 %) | 3/4 (75 %) | 2/3 (67 %) |" in md
    back = [TrialResult.from_dict(json.loads(line)) for line in paths["trials"].read_text().splitlines()]
    assert back == results


@pytest.mark.slow
def test_sim_command_writes_report_and_gif(tmp_path):
    pytest.importorskip("mujoco")
    from graspclip.cli import main
    from graspclip.robot.video import frame_count

    out, gif = tmp_path / "res", tmp_path / "trial.gif"
    code = main(["sim", "--model", "oracle", "--objects", "1", "--trials", "2", "--seed", "3", "--image-size", "96",
                 "--instances", "hammer_00,screwdriver_00", "--out", str(out), "--video", str(gif)])
    assert code == 0
    rows = list(csv.DictReader(open(out / "sim.csv")))
    assert [r["setting"] for r in rows] == ["n1"] and rows[0]["trials"] == "2"
    assert int(rows[0]["perc"]) >= int(rows[0]["plan"]) >= int(rows[0]["act"])
    trials = [json.loads(line) for line in (out / "sim_trials.jsonl").read_text().splitlines()]
    assert [t["seed"] for t in trials] == [3, 4] and all(t["instance_ids"][0] in ("hammer_00", "screwdriver_00")
                                                          for t in trials)
    assert all(t["strict"]["rank"] == 1 and t["stack"] is not None and t["retry"] is None for t in trials)  # oracle
    assert frame_count(gif) > 20  # observation, approach, close, lift, hold
    md = (out / "sim.md").read_text()
    assert "--seed 3 --image-size 96 --instances hammer_00,screwdriver_00" in md and "seeds 3..4" in md
    media = sorted(p.name for p in (out / "sim_media").iterdir())
    assert media and set(media) <= {"n1-success.gif", "n1-failure.gif"}
    assert all(f"(sim_media/{m})" in md for m in media) and frame_count(out / "sim_media" / media[0]) > 5


def test_sim_command_rejects_bad_arguments(capsys):
    from graspclip.cli import main

    assert main(["sim", "--trials", "0"]) == 1
    assert "--trials must be >= 1" in capsys.readouterr().err
    assert main(["sim", "--instances", "knife_99", "--trials", "1"]) == 1
    assert "knife_99" in capsys.readouterr().err
