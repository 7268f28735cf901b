"""The Table-II-like report (cumulative counts, files) and the `graspclip sim` command."""

from __future__ import annotations

import csv
import json
import os

import pytest

from graspclip.robot.report import CSV_COLUMNS, format_markdown, summarize, write_report
from graspclip.robot.trial import TrialResult, setting_name


def _result(setting: str, perc: bool, plan: bool, act: bool) -> TrialResult:
    return TrialResult(setting, 0, ["knife_00"], 0, "knife", "cut", "cut with the knife", False,
                       perc=perc, plan=plan, act=act)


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
    assert (n1.trials, n1.perc, n1.plan, n1.act) == (5, 4, 3, 3) and n1.success == pytest.approx(0.6)
    paths = write_report(tmp_path / "out", results, "oracle", 7)
    with open(paths["csv"]) as f:
        table = list(csv.reader(f))
    assert tuple(table[0]) == CSV_COLUMNS and table[1] == ["n1", "5", "4", "3", "3", "0.6000"]
    md = paths["md"].read_text()
    assert "| n1 | 4/5 | 3/5 | 3/5 | 60.00 % |" in md and "95 % (19/19/19 of 20)" in md
    assert len(paths["trials"].read_text().splitlines()) == 6
    umask = os.umask(0)
    os.umask(umask)
    assert all(p.stat().st_mode & 0o777 == 0o666 & ~umask for p in paths.values())  # ordinary files, not 0600
    assert "seed 7" in format_markdown(rows, "oracle", 7)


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
    assert frame_count(gif) > 20  # observation, approach, close, lift, hold


def test_sim_command_rejects_bad_arguments(capsys):
    from graspclip.cli import main

    assert main(["sim", "--trials", "0"]) == 1
    assert "--trials must be >= 1" in capsys.readouterr().err
    assert main(["sim", "--instances", "knife_99", "--trials", "1"]) == 1
    assert "knife_99" in capsys.readouterr().err
