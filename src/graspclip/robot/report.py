"""The Table-II-like report of simulated trials: Perc / Plan / Act counts and overall success.

Counts are cumulative, as in the paper's Table II: Plan counts trials that passed Perc and
Plan, Act those that passed all three; overall success = Act / trials.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from ..metrics import success_rate
from .files import write_public
from .trial import SETTINGS, TrialResult

CSV_COLUMNS = ("setting", "trials", "perc", "plan", "act", "success")
PAPER_TABLE_II = {"n1": (19, 19, 19), "n2": (19, 18, 18), "n4-light": (18, 18, 17), "n4-heavy": (15, 14, 14)}  # of 20
REPORT_MD, REPORT_CSV, TRIALS_JSONL = "sim.md", "sim.csv", "sim_trials.jsonl"


@dataclass(frozen=True)
class SettingSummary:
    setting: str
    trials: int
    perc: int
    plan: int
    act: int

    @property
    def success(self) -> float:
        return self.act / self.trials if self.trials else float("nan")


def summarize(results: Iterable[TrialResult]) -> list[SettingSummary]:
    """One row per setting, in the paper's order (unknown settings after, by name)."""
    by: dict[str, list[TrialResult]] = {}
    for r in results:
        by.setdefault(r.setting, []).append(r)
    order = [s for s in SETTINGS if s in by] + sorted(s for s in by if s not in SETTINGS)
    return [SettingSummary(s, len(by[s]), sum(r.perc for r in by[s]), sum(r.perc and r.plan for r in by[s]),
                           sum(r.perc and r.plan and r.act for r in by[s])) for s in order]


def format_markdown(rows: Sequence[SettingSummary], predictor: str, seed: int, notes: Sequence[str] = ()) -> str:
    lines = [f"# Simulated grasping trials (predictor: {predictor}, seed {seed})", "",
             "Cumulative stage counts as in the paper's Table II (real robot); overall success = Act / trials, "
             "with a 95 % Wilson interval.", "",
             "| setting | Perc | Plan | Act | overall | 95 % CI | paper (Table II) |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        rate = success_rate([True] * r.act + [False] * (r.trials - r.act))
        paper = PAPER_TABLE_II.get(r.setting)
        ref = f"{paper[2] * 5:.0f} % ({paper[0]}/{paper[1]}/{paper[2]} of 20)" if paper else ""
        lines.append(f"| {r.setting} | {r.perc}/{r.trials} | {r.plan}/{r.trials} | {r.act}/{r.trials} | "
                     f"{100 * r.success:.2f} % | {100 * rate.ci_low:.0f}-{100 * rate.ci_high:.0f} % | {ref} |")
    lines += [""] + [f"- {n}" for n in notes]
    return "\n".join(lines).rstrip() + "\n"


def format_csv(rows: Sequence[SettingSummary]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in rows:
        w.writerow([r.setting, r.trials, r.perc, r.plan, r.act, f"{r.success:.4f}"])
    return buf.getvalue()


def write_report(out_dir: str | os.PathLike, results: Sequence[TrialResult], predictor: str, seed: int,
                 notes: Sequence[str] = ()) -> dict[str, Path]:
    """``sim.md``, ``sim.csv`` and per-trial ``sim_trials.jsonl`` in ``out_dir`` (each written atomically)."""
    out = Path(out_dir)
    rows = summarize(results)
    paths = {"md": out / REPORT_MD, "csv": out / REPORT_CSV, "trials": out / TRIALS_JSONL}
    write_public(paths["md"], format_markdown(rows, predictor, seed, notes).encode("utf-8"))
    write_public(paths["csv"], format_csv(rows).encode("utf-8"))
    write_public(paths["trials"], "".join(json.dumps(r.to_dict()) + "\n" for r in results).encode("utf-8"))
    return paths

