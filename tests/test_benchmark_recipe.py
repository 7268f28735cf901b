"""The benchmark's training recipe (docs/benchmark.md): cosine over the run's steps with a capped warm-up
and circular smooth angle labels by default, keyed into runs and records; the loss options every
network takes, and the others refused; a stopped training stops the benchmark, resumably. Tiny models."""

from __future__ import annotations

import argparse
import csv
import json
import shutil

import pytest

from graspclip.baselines.names import SHARED_MODEL_OPTIONS, UNSHARED_MODEL_OPTIONS
from graspclip.baselines.registry import NETWORKS
from graspclip.benchmark import Benchmark, BenchmarkConfig, report_from_records
from graspclip.benchmark.records import settings_key
from graspclip.benchmark.runner import Stopped
from graspclip.errors import GraspclipError
from graspclip.train.config import BOOL_MODEL_OPTIONS, MODEL_OPTIONS, TrainConfig
from test_benchmark import TINY, records, run, tiny_config, tiny_encoder
from test_data_helpers import reference_dataset
from helpers.train import single_thread

MANIFEST = "0" * 64
ONE_CELL = dict(methods=("graspclip",), splits=("scene",), qualitative=0)
STEPS = 4


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield


def keys(**options) -> tuple[str, str, str]:
    cfg = BenchmarkConfig(data="D", out="O", **options).validate(need_data=False)
    return tuple(settings_key(s, MANIFEST) for s in (cfg.run_settings(), cfg.head_settings(), cfg.result_settings()))


def test_the_default_is_the_studys_recipe_with_the_warm_up_capped_for_tiny_runs():
    cfg = BenchmarkConfig(data="D", out="O")
    assert (cfg.lr, cfg.batch_size, cfg.model_options) == (3e-4, 8, {"angle_label_sigma": 2.0})
    assert cfg.schedule() == {"lr_schedule": "cosine", "warmup_steps": 100, "schedule_steps": cfg.steps}
    assert BenchmarkConfig(data="D", out="O", steps=13500).schedule()["warmup_steps"] == 100
    assert BenchmarkConfig(data="D", out="O", steps=100).schedule()["warmup_steps"] == 20  # a fifth at most
    assert BenchmarkConfig(data="D", out="O", steps=STEPS).schedule()["warmup_steps"] == 0  # --quick
    assert BenchmarkConfig(data="D", out="O", steps=STEPS, warmup_steps=3).schedule()["warmup_steps"] == 3
    assert BenchmarkConfig(data="D", out="O", lr_schedule="constant").schedule() == {
        "lr_schedule": "constant", "warmup_steps": 0, "schedule_steps": None}  # the old recipe


def test_the_recipe_keys_runs_and_records_and_the_head_only_on_what_it_reads():
    run0, head0, result0 = keys()
    for other in (dict(lr_schedule="constant"), dict(warmup_steps=10), dict(model_options={}),
                  dict(model_options={"angle_label_sigma": 4}), dict(model_options={"angle_label_sigma": 2, "beta": 5})):
        run1, head1, result1 = keys(**other)
        assert run1 != run0 and result1 != result0, other  # another recipe never reuses a run or a record
        assert head1 == head0, other  # the image-text head does not depend on the networks' training
    assert keys(model_options={"angle_label_sigma": 2.0}) == keys()  # 2 and 2.0 are the same run
    assert keys(warmup_steps=100) == keys()  # the default, spelt out
    # under cosine the decay's length is the steps, so another --steps is another run; a constant lr trains on
    assert keys(steps=600)[0] != run0
    assert keys(lr_schedule="constant", steps=600)[0] == keys(lr_schedule="constant")[0]


@pytest.mark.parametrize("name", sorted(UNSHARED_MODEL_OPTIONS))
def test_a_model_option_not_every_network_takes_is_refused_with_the_reason(name):
    value = "preset" if name == "decoding" else True if name in BOOL_MODEL_OPTIONS else 1
    with pytest.raises(GraspclipError, match=f"model option {name} does not apply to every method's network"):
        BenchmarkConfig(data="D", out="O", model_options={name: value}).validate()
    with pytest.raises(GraspclipError, match="unknown model option 'colour'"):
        BenchmarkConfig(data="D", out="O", model_options={"colour": 1}).validate()
    with pytest.raises(GraspclipError, match="unknown lr schedule 'step'"):
        BenchmarkConfig(data="D", out="O", lr_schedule="step").validate()
    assert sorted((*SHARED_MODEL_OPTIONS, *UNSHARED_MODEL_OPTIONS)) == sorted(MODEL_OPTIONS)


def test_every_network_takes_the_shared_loss_options():
    from test_benchmark import tiny_encoder as encoder

    for net in NETWORKS.values():
        config = net.model_config("cpu", "offline", {}, {**TINY, "angle_label_sigma": 2.0, "beta": 5.0})
        model = net.build(config, encoder(config.encoder))
        assert model.label_kernel is not None and model.config.beta == 5.0, net.name  # the smooth labels' kernel
    # why object_weight is refused: CLIPort-S replaces the fusion that would carry its head
    cliport = NETWORKS["cliport-s"]
    config = cliport.model_config("cpu", "offline", {}, {**TINY, "object_weight": 1.0})
    assert getattr(cliport.build(config, encoder("offline")).fusion, "object_head", None) is None


def test_command_line_recipe_options():
    from graspclip.commands.benchmark import build_config

    def args(**kw):
        return argparse.Namespace(**{"out": "results", "quick": False, "data": "D", **kw})

    assert build_config(args()).model_options == {"angle_label_sigma": 2.0}
    cfg = build_config(args(lr_schedule="constant", warmup_steps=5, model_options=[("beta", 5)], num_workers=2))
    assert cfg.schedule() == {"lr_schedule": "constant", "warmup_steps": 5, "schedule_steps": None}
    assert cfg.model_options == {"angle_label_sigma": 2.0, "beta": 5.0} and cfg.num_workers == 2  # over the default
    assert build_config(args(model_options=[("angle_label_sigma", 0)])).model_options == {"angle_label_sigma": 0.0}


@pytest.fixture(scope="module")
def one_cell(tmp_path_factory):
    """GraspCLIP on the scene split at the default recipe, 4 steps."""
    with single_thread():
        data = reference_dataset(tmp_path_factory)
        out = tmp_path_factory.mktemp("recipe")
        bench = run(tiny_config(data, out, steps=STEPS, model_options={"angle_label_sigma": 2}, **ONE_CELL))
    return data, out, bench


def test_the_cosine_decay_reaches_zero_at_the_runs_last_step(one_cell):
    _, out, bench = one_cell
    run_dir = bench.layout.run_dir("graspclip", "scene", bench.run_key)
    trained = TrainConfig.load(run_dir / "config.json")
    assert (trained.lr_schedule, trained.schedule_steps, trained.warmup_steps) == ("cosine", STEPS, 0)
    assert trained.model_options == {"angle_label_sigma": 2.0}
    assert json.loads((run_dir / "final" / "config.json").read_text())["angle_label_sigma"] == 2.0
    assert trained.lr_factor(STEPS) == 0.0 < trained.lr_factor(STEPS - 1)
    with open(run_dir / "metrics.csv", newline="") as f:
        logged = {int(r["step"]): float(r["lr"]) for r in csv.DictReader(f) if r.get("lr")}
    assert logged and all(lr == pytest.approx(3e-4 * trained.lr_factor(step - 1)) for step, lr in logged.items())
    assert logged[STEPS] < logged[1]  # decayed
    [record] = records(out).values()
    assert record["settings"]["schedule_steps"] == STEPS and record["settings"]["lr_schedule"] == "cosine"
    assert record["settings"]["model_options"] == {"angle_label_sigma": 2.0}


def test_records_of_another_recipe_are_not_reused_and_the_report_says_so(one_cell, tmp_path):
    data, out, _ = one_cell
    old = shutil.copytree(out / "records", tmp_path / "old" / "records")
    [(name, record)] = records(old.parent).items()
    # as the code before the recipe wrote it: no schedule, no loss options in its settings
    settings = {k: v for k, v in record["settings"].items()
                if k not in ("lr_schedule", "warmup_steps", "schedule_steps", "model_options")}
    key = settings_key(settings, record["manifest_sha256"])
    (old / name).unlink()
    (old / f"graspclip__scene__{key}.json").write_text(json.dumps({**record, "settings": settings, "key": key}))
    (old.parent / "perception.md").write_text("a report of the old recipe")
    config = tiny_config("", old.parent, steps=STEPS, **ONE_CELL).validate(need_data=False)
    with pytest.raises(GraspclipError, match=r"1 record made with other settings or data \(lr_schedule in 1, "
                                             r"model_options in 1, schedule_steps in 1, warmup_steps in 1\)"):
        report_from_records(config)
    assert (old.parent / "perception.md").read_text() == "a report of the old recipe"
    # beside the new recipe's record: the report counts the old one out, and the matrix does not reuse it
    shutil.copy(out / "records" / name, old / name)
    text = report_from_records(config)["perception.md"].read_text()
    assert "Records: 1 of the 1 (method, split) cells" in text and "1 record made with other settings" in text
    assert "decayed to 0 by a cosine over the 4 steps; circular smooth angle labels of sigma 2 bins" in text
    assert "--lr-schedule cosine" not in text  # no provenance here: only what the records say
    (old / name).unlink()
    again = run(tiny_config(data, old.parent, steps=STEPS, cache=str(tmp_path / "cache"), **ONE_CELL))
    assert again.stats["trained"] == [("graspclip", "scene")]


def test_a_stopped_training_stops_the_benchmark_and_the_rerun_resumes(one_cell, tmp_path, monkeypatch):
    from graspclip.train import loop

    data, _, _ = one_cell
    init = loop.Trainer.__init__

    def stopping(self, *args, **kwargs):  # as SIGTERM (timeout) does: stop after step 2, with a checkpoint
        init(self, *args, **kwargs, on_step=lambda trainer, step: step == 2 and trainer.request_stop())

    config = tiny_config(data, tmp_path / "out", steps=STEPS, cache=str(tmp_path / "cache"), **ONE_CELL)
    with monkeypatch.context() as patch:
        patch.setattr(loop.Trainer, "__init__", stopping)
        with pytest.raises(Stopped, match="run the same command again to resume"):
            Benchmark(config, encoder_factory=tiny_encoder, log=lambda message: None).run()
    assert not records(tmp_path / "out")
    again = run(config)
    assert again.stats["trained"] == [("graspclip", "scene")]
    [record] = records(tmp_path / "out").values()
    sessions = record["training"]["sessions"]
    assert [(s["from_step"], s["to_step"]) for s in sessions] == [(0, 2), (2, STEPS)]  # resumed, not redone
