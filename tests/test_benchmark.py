"""`graspclip benchmark` on tiny models and the 64-px reference dataset: every method on every split,
resume (a rerun with everything stored trains and evaluates nothing), the CSV's exact columns, the
report; and --quick end to end with the real encoders (slow)."""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import os
import subprocess
import sys

import pytest
import torch
from PIL import Image

from graspclip.baselines.registry import METHODS
from graspclip.benchmark import Benchmark, BenchmarkConfig
from graspclip.benchmark.defaults import SPLIT_LABELS
from graspclip.errors import GraspclipError
from graspclip.models.encoders import FrozenEncoder
from test_data_helpers import reference_dataset
from test_train_support import INPUT, TinyText, TinyVisual, single_thread

EXPECTED_COLUMNS = ["method", "split", "n", "success", "ci_low", "ci_high", "j5"]
EXPECTED_METHODS = ["graspclip", "tag", "clip+tag", "og+tag", "cliport-s", "cog-only", "fag-only", "fag-cog",
                    "random-encoders"]
EXPECTED_SPLITS = ["scene", "instance", "category", "category-task"]
TINY = dict(input_size=INPUT, map_size=INPUT // 2, high_dim=16, stage_dims=(16, 8), num_heads=2, ffn_ratio=1,
            decoder_dims=(8,), decoder_upsample=(1,))
EVAL_LIMIT = 4
NETWORKS_PER_SPLIT = 7


def tiny_encoder(name: str, **options) -> FrozenEncoder:
    """A tiny encoder for any name; "random" gets other weights, as the real random encoder has."""
    with torch.random.fork_rng():
        torch.manual_seed(1 if name == "random" else 0)
        return FrozenEncoder(TinyVisual(), TinyText())


def tiny_config(data, out, **overrides) -> BenchmarkConfig:
    values = dict(data=str(data), out=str(out), steps=2, batch_size=2, eval_limit=EVAL_LIMIT, model_overrides=TINY,
                  crop_size=32, cache=str(out / "cache"), progress=False, qualitative=2)
    return BenchmarkConfig(**{**values, **overrides})


def run(config) -> Benchmark:
    bench = Benchmark(config, encoder_factory=tiny_encoder, log=lambda message: None)
    bench.run()
    return bench


def mtimes(root) -> dict[str, int]:
    return {str(p): p.stat().st_mtime_ns for sub in ("runs", "evals") for p in (root / sub).rglob("*")}


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    """One full tiny benchmark; the tests below read it, and rerun on it."""
    with single_thread():
        data = reference_dataset(tmp_path_factory)
        out = tmp_path_factory.mktemp("bench")
        bench = run(tiny_config(data, out))
    return data, out, bench


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield



def test_first_run_trains_every_network_and_evaluates_every_method(first):
    _, out, bench = first
    assert len(bench.stats["trained"]) == NETWORKS_PER_SPLIT * len(EXPECTED_SPLITS)
    assert sorted(bench.stats["heads"]) == sorted(SPLIT_LABELS)
    assert len(bench.stats["evaluated"]) == len(EXPECTED_METHODS) * len(EXPECTED_SPLITS) * 2  # two template sets
    assert {n for n, _ in bench.stats["trained"]} == {"graspclip", "tag", "cliport-s", "cog-only", "fag-only",
                                                      "fag-cog", "random-encoders"}  # clip+tag, og+tag reuse tag


def test_rerun_with_everything_present_trains_and_evaluates_nothing(first):
    data, out, _ = first
    before = mtimes(out)
    again = run(tiny_config(data, out))
    assert again.stats == {"trained": [], "heads": [], "evaluated": []}
    assert mtimes(out) == before  # not a run directory or evaluation touched


def test_resume_redoes_only_what_is_missing_or_stale(first, tmp_path):
    data, out, _ = first
    (out / "evals" / "og+tag__scene__heldout.json").unlink()
    again = run(tiny_config(data, out))
    assert again.stats == {"trained": [], "heads": [], "evaluated": [("og+tag", "scene", "heldout")]}
    other = run(tiny_config(data, out, eval_limit=EVAL_LIMIT - 1, methods=("tag",), splits=("category-task",)))
    assert other.stats["trained"] == [] and len(other.stats["evaluated"]) == 2  # a new limit: stored ones are stale
    run(tiny_config(data, out))  # the module's other tests read the full report


def test_qualitative_page_is_redrawn_when_drawn_from_other_data(first):
    data, out, _ = first
    page, drawn_from = out / "qualitative.png", out / "qualitative.json"
    record = json.loads(drawn_from.read_text())
    assert record["manifest_sha256"] == hashlib.sha256((data / "manifest.json").read_bytes()).hexdigest()
    kept = page.stat().st_mtime_ns
    run(tiny_config(data, out))
    assert page.stat().st_mtime_ns == kept  # same data and settings: kept
    drawn_from.write_text(json.dumps({**record, "manifest_sha256": "0" * 64}))  # as if drawn from other data
    run(tiny_config(data, out))
    assert page.stat().st_mtime_ns != kept and json.loads(drawn_from.read_text()) == record


def test_report_only_rewrites_the_report_from_stored_results(first):
    data, out, _ = first
    before = mtimes(out)
    (out / "perception.csv").unlink()
    bench = Benchmark(tiny_config(data, out, splits=("scene", "instance")), encoder_factory=tiny_encoder)
    bench.report()
    assert bench.stats == {"trained": [], "heads": [], "evaluated": []} and mtimes(out) == before
    with open(out / "perception.csv", newline="") as f:
        assert {r[1] for r in list(csv.reader(f))[1:]} == {"scene", "instance"}
    run(tiny_config(data, out))  # the module's other tests read the full report


def test_csv_has_exactly_the_specified_columns_methods_and_splits(first):
    _, out, _ = first
    for name in ("perception.csv", "perception_heldout.csv"):
        with open(out / name, newline="") as f:
            rows = list(csv.reader(f))
        assert rows[0] == EXPECTED_COLUMNS
        assert sorted({r[0] for r in rows[1:]}) == sorted(EXPECTED_METHODS) == sorted(METHODS)
        assert sorted({r[1] for r in rows[1:]}) == sorted(EXPECTED_SPLITS)
        assert len(rows) == 1 + len(EXPECTED_METHODS) * len(EXPECTED_SPLITS)
        for row in rows[1:]:
            n, success, low, high, j5 = int(row[2]), *map(float, row[3:])
            assert n == EVAL_LIMIT and 0 <= low <= success <= high <= 100 and success <= j5 <= 100


def test_report_has_the_papers_numbers_provenance_and_pictures(first):
    data, out, _ = first
    text = (out / "perception.md").read_text()
    assert "88.02" in text and "38.77" in text and "72.38" in text  # Tables I and III beside ours
    manifest = hashlib.sha256((data / "manifest.json").read_bytes()).hexdigest()
    assert manifest in text and "Git commit" in text and "held-out templates" in text
    assert "graspclip benchmark --data" in text  # the equivalent command
    assert "upper bound" in text and "contrastive image-text head" in text
    assert "## Targets" in text and "- scene: " in text and "Observed, best first" in text
    for name in ("perception.png", "qualitative.png"):
        with Image.open(out / name) as im:
            assert im.size[0] > 100 and im.size[1] > 100


def test_command_line_options():
    from graspclip.commands.benchmark import build_config

    def args(**kw):
        base = dict(out="results", quick=False)
        return argparse.Namespace(**{**base, **kw})

    cfg = build_config(args(data="D", splits=["category-task", "scene"], eval_limit=0, methods=["tag"]))
    assert cfg.splits == ("category_task", "scene") and cfg.eval_limit is None and cfg.methods == ("tag",)
    with pytest.raises(GraspclipError, match="leave out --data"):
        build_config(args(data="D", quick=True))
    with pytest.raises(GraspclipError, match="--data DIR"):
        build_config(args())
    with pytest.raises(GraspclipError, match="unknown split"):
        BenchmarkConfig(data="D", out="O", splits=("kitchen",))


def test_help_does_not_load_torch():
    code = "import sys; from graspclip.cli import build_parser; build_parser(); print('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() \
        == "False"


@pytest.mark.slow
def test_quick_runs_every_method_end_to_end(tmp_path, capsys):
    """The real thing at toy size: generated data, offline encoders, all methods and splits."""
    from graspclip.cli import main

    os.environ.setdefault("MUJOCO_GL", "egl")
    out = tmp_path / "quick"
    assert main(["benchmark", "--quick", "--out", str(out), "--cache", str(tmp_path / "cache"), "--threads", "1",
                 "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert f"trained {NETWORKS_PER_SPLIT * len(EXPECTED_SPLITS)} networks" in printed
    with open(out / "perception.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == EXPECTED_COLUMNS and len(rows) == 1 + len(EXPECTED_METHODS) * len(EXPECTED_SPLITS)
    assert (out / "qualitative.png").is_file() and (out / "quick-data" / "manifest.json").is_file()
