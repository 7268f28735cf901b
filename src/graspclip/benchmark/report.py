"""The benchmark's report from the stored evaluations: CSV, Markdown (ours beside the paper's), chart.

    OUT/perception.csv          instructions from training templates   columns CSV_COLUMNS, values in %
    OUT/perception_heldout.csv  the same methods and splits, held-out templates
    OUT/perception.md           Tables I and III, the held-out result, notes, how to reproduce
    OUT/perception.png          bar chart (ours with 95 % intervals, the paper's as markers)
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from ..baselines.registry import METHODS
from ..baselines.tag import TAG_CANDIDATES
from ..fileio import write_text_atomic
from .config import BenchmarkConfig
from .defaults import SPLIT_LABELS
from .layout import Layout, read_json, save_png
from .paper import PaperNumbers, paper_numbers
from .targets import MAIN, target_lines

CSV_COLUMNS = ("method", "split", "n", "success", "ci_low", "ci_high", "j5")
CSV_FILES = {"train": "perception.csv", "heldout": "perception_heldout.csv"}
MARKDOWN_FILE = "perception.md"
CHART_FILE = "perception.png"
QUALITATIVE_FILE = "qualitative.png"
PERCENT = 100.0
DIGITS = 2


@dataclass(frozen=True)
class Result:
    method: str
    split: str  # report name (category-task)
    templates: str
    n: int
    success: float | None  # percent; None without samples
    ci_low: float | None
    ci_high: float | None
    j5: float | None
    trained_step: int | None
    seconds: float | None

    def csv_row(self) -> list:
        return [self.method, self.split, self.n, *("" if v is None else v for v in
                                                  (self.success, self.ci_low, self.ci_high, self.j5))]


def _percent(rate: dict, key: str) -> float | None:
    value = rate.get(key)
    return None if value is None else round(PERCENT * value, DIGITS)


def load_results(layout: Layout, config: BenchmarkConfig) -> list[Result]:
    """The stored evaluations of the configured methods and splits, in table order (current settings only)."""
    out = []
    for method in (m for m in METHODS if m in config.methods):
        for split in config.splits:
            for templates in config.templates:
                record = read_json(layout.eval_path(method, split, templates))
                if record is None or record.get("settings") != config.result_settings():
                    continue
                report = record["report"]
                top1, j5 = report["success"], report[f"j_at_{report['top_k']}"]
                out.append(Result(method, SPLIT_LABELS[split], templates, report["n"], _percent(top1, "rate"),
                                  _percent(top1, "ci_low"), _percent(top1, "ci_high"), _percent(j5, "rate"),
                                  record.get("trained_step"), record.get("seconds")))
    return out


def csv_text(results: list[Result]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    writer.writerows(r.csv_row() for r in results)
    return buf.getvalue()


def _cell(r: Result | None, paper: float | None) -> str:
    ours = "—"
    if r is not None and r.success is not None:
        ours = f"**{r.success:.1f}** [{r.ci_low:.1f}, {r.ci_high:.1f}], J@5 {r.j5:.1f}"
    return ours + ("" if paper is None else f" (paper {paper:.2f})")


def _table(results: list[Result], methods: list[str], splits: list[str], templates: str, paper: PaperNumbers | None,
           table: str | None) -> list[str]:
    by_key = {(r.method, r.split): r for r in results if r.templates == templates}
    lines = ["| method | " + " | ".join(splits) + " |", "| --- |" + " --- |" * len(splits)]
    for m in methods:
        numbers = paper.tables.get(table, {}).get(m, {}) if paper is not None else {}
        lines.append(f"| {m} | " + " | ".join(_cell(by_key.get((m, s)), numbers.get(s)) for s in splits) + " |")
    return lines


def notes(config: BenchmarkConfig, paper: PaperNumbers) -> list[str]:
    clip = config.encoder == "clip-rn50"
    similarity = ("CLIP RN50's own image-text similarity (attention-pooled layer4 against the projected sentence)"
                  if clip else "a small contrastive image-text head trained on object crops (instance boxes from "
                  "each training scene's instance.png) and their category names, standing in for CLIP: the "
                  f"{config.encoder} encoders have no joint image-text space")
    lines = [f"- Encoders: `{config.encoder}`, preset `{config.preset}`; every network trained {config.steps} steps "
             f"of batch {config.batch_size} (lr {config.lr:g}, seed {config.seed}) on its split's training side.",
             f"- TAG picks at random (seeded by the image, blind to the instruction) among its top {TAG_CANDIDATES} "
             "quality peaks; CLIP+TAG and OG+TAG use the same trained TAG network.",
             f"- CLIP+TAG and OG+TAG score images against instructions with {similarity}.",
             "- OG+TAG's object proposals are the renderer's instance boxes (perfect detections): an upper bound on "
             "OG+TAG with a real detector."]
    for name, other in paper.others.items():
        numbers = ", ".join(f"{v:.2f}" for v in other["numbers"])
        lines.append(f"- The paper's {name} ({numbers}): {other['note'].strip()}")
    lines += [f"- {name}: {why}." for name, why in paper.not_in_paper.items() if name in config.methods]
    lines += [f"- `{m}`: {METHODS[m].summary}." for m in METHODS if m in config.methods]
    return lines


def reproduction(layout: Layout, results: list[Result]) -> list[str]:
    record = read_json(layout.provenance) or {}
    invocations = record.get("invocations", [])
    lines = ["Commands run into this directory (in order):", "", "```"]
    lines += [f"{inv['command']}    # {inv['started']}, graspclip {inv['git_commit']}" for inv in invocations]
    lines += ["```", ""]
    if invocations:
        lines += ["The last one with every option that changes a number spelt out:", "", "```",
                  invocations[-1]["equivalent_command"], "```", ""]
    dataset = record.get("dataset", {})
    lines.append(f"- Dataset: `{dataset.get('path')}`, manifest sha256 `{dataset.get('manifest_sha256')}`")
    lines.append(f"- Seeds: {', '.join(f'{k} {v}' for k, v in record.get('seeds', {}).items())}")
    commits = sorted({inv["git_commit"] for inv in record.get("invocations", [])})
    lines.append(f"- Git commit{'s' if len(commits) > 1 else ''}: {', '.join(f'`{c}`' for c in commits)}")
    seconds = sum(r.seconds or 0.0 for r in results)
    lines.append(f"- Evaluation time of the stored results: {seconds / 60:.1f} min in all")
    return lines


def markdown(layout: Layout, config: BenchmarkConfig, results: list[Result], paper: PaperNumbers) -> str:
    splits = [SPLIT_LABELS[s] for s in config.splits]
    n = sorted({r.n for r in results})
    limit = f"up to {config.eval_limit} evenly spaced" if config.eval_limit else "all"
    table1 = [m for m in METHODS if m in config.methods and METHODS[m].table == "I"]
    table3 = [m for m in METHODS if m in config.methods and (METHODS[m].table == "III" or m == "graspclip")]
    out = ["# Perception benchmark (the paper's Tables I and III)", "",
           f"Top-1 success in % with its 95 % Wilson interval, and J@5, on {limit} test samples of each split "
           f"(n = {', '.join(map(str, n)) or '—'}). The paper's numbers are in brackets: {paper.source}. They come "
           "from its own dataset and CLIP encoders trained 500 epochs; read them for the ordering of the methods.", ""]
    if table1:
        out += ["## Table I: baselines", "", *_table(results, table1, splits, "train", paper, "I"), ""]
    if table3:
        out += ["## Table III: ablations", "", *_table(results, table3, splits, "train", paper, "III"), ""]
    if table1 and table3:
        out += ["## Targets", "", *target_lines(results, splits, [m for m in table1 if m != MAIN]), ""]
    if "heldout" in config.templates:
        out += ["## Instructions from the 16 held-out templates", "",
                *_table(results, [m for m in METHODS if m in config.methods], splits, "heldout", None, None), ""]
    out += ["## Notes", "", *notes(config, paper), "", f"![success per split]({CHART_FILE})", ""]
    if (layout.out / QUALITATIVE_FILE).is_file():
        out += [f"![GraspCLIP (red-blue) beside OG+TAG (yellow-green, its box in green)]({QUALITATIVE_FILE})", ""]
    out += ["## How these numbers were made", "", *reproduction(layout, results), ""]
    return "\n".join(out)


def write_report(layout: Layout, config: BenchmarkConfig) -> dict[str, Path]:
    from .chart import draw_chart

    paper = paper_numbers()
    results = load_results(layout, config)
    paths = {}
    for templates, name in CSV_FILES.items():
        if templates in config.templates:
            paths[name] = write_text_atomic(layout.report(name),
                                            csv_text([r for r in results if r.templates == templates]))
    chart = draw_chart([r for r in results if r.templates == "train"], [SPLIT_LABELS[s] for s in config.splits],
                       paper)
    paths[CHART_FILE] = save_png(chart, layout.report(CHART_FILE))
    paths[MARKDOWN_FILE] = write_text_atomic(layout.report(MARKDOWN_FILE), markdown(layout, config, results, paper))
    return {k: Path(v) for k, v in paths.items()}
