"""The training loop end to end on a tiny model: outputs, exact resume, config checks."""

from __future__ import annotations

import csv
import json
import os
import signal

import pytest
import torch

from graspclip.errors import GraspclipError
from graspclip.models import GraspCLIP
from graspclip.models.encoders import FrozenEncoder
from graspclip.train import TrainConfig, Trainer
from helpers.train import (FakeGraspDataset, TinyText, TinyVisual, run_dir_tensors, single_thread,
                           tiny_model)

SAMPLES = 5  # with batch 2: batches of 2, 2, 1, so steps cross epochs and hit the short batch
STEPS = 7


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield


class Interrupt(Exception):
    """Stands in for a crash (kill -9, a node failure) after some step."""


def run(tmp_path, name, steps=STEPS, on_step=None, validate=False, train_data=None, **options):
    model = tiny_model(seed=0)
    values = dict(out=str(tmp_path / name), steps=steps, batch_size=2, checkpoint_every=2, eval_every=3,
                  log_every=2, cache=str(tmp_path / "cache"), seed=5)
    cfg = TrainConfig(**{**values, **options})
    data = train_data if train_data is not None else FakeGraspDataset(SAMPLES, model=model)
    trainer = Trainer(cfg, model=model, train_data=data, validate=validate, progress=False, on_step=on_step,
                      eval_data=FakeGraspDataset(4, side="test", with_maps=False, model=model))
    return trainer.run(), model


def test_run_writes_metrics_checkpoint_best_and_final(tmp_path):
    result, model = run(tmp_path, "run", validate=True)
    run_dir = tmp_path / "run"
    assert result.step == STEPS and not result.stopped and result.samples_per_s > 0
    rows = list(csv.DictReader(open(run_dir / "metrics.csv")))
    train_rows = [r for r in rows if r["loss"]]
    val_rows = [r for r in rows if r["val_success"]]
    assert [int(r["step"]) for r in train_rows] == [1, 2, 4, 6, 7]
    assert [int(r["step"]) for r in val_rows] == [3, 6, 7] and all(r["val_n"] == "4" for r in val_rows)
    assert {"loss_quality", "loss_angle", "loss_width"} <= set(rows[0])
    assert (run_dir / "checkpoint" / "state.json").is_file() and (run_dir / "tb").is_dir()
    assert result.best_step in (3, 6, 7)
    umask = os.umask(0)
    os.umask(umask)
    for path in ("config.json", "metrics.csv", "summary.json", "checkpoint/optimizer.safetensors",
                 "best/model.safetensors", "final/training.json"):  # readable like any file, not 0600
        assert (run_dir / path).stat().st_mode & 0o777 == 0o666 & ~umask, path
    saved = json.loads((run_dir / "checkpoint" / "state.json").read_text())["train"]
    assert (saved["best_step"], saved["best_success"]) == (result.best_step, result.best_success)
    for saved in ("best", "final"):
        loaded = GraspCLIP.from_pretrained(run_dir / saved, encoder=FrozenEncoder(TinyVisual(), TinyText()))
        assert set(loaded.trainable_state_dict()) == set(model.trainable_state_dict())
    final = run_dir_tensors(run_dir / "final" / "model.safetensors")
    assert all(torch.equal(final[k], v) for k, v in model.trainable_state_dict().items())
    assert not torch.equal(final["decoder.quality.weight"], tiny_model(seed=0).decoder.quality.weight)


@pytest.mark.parametrize("how", ["crash", "stop", "sigint"])
def test_interrupted_run_resumes_to_identical_weights(tmp_path, how):
    straight, _ = run(tmp_path, "straight")

    def interrupt(trainer, step):
        if step == 5:  # a crash after step 5 loses it (last checkpoint: 4); a stop checkpoints at 5
            if how == "crash":
                raise Interrupt
            if how == "sigint":  # Ctrl-C: the handler asks the loop to stop after this step
                os.kill(os.getpid(), signal.SIGINT)
            else:
                trainer.request_stop()

    if how == "crash":
        with pytest.raises(Interrupt):
            run(tmp_path, "resumed", on_step=interrupt)
    else:
        stopped, _ = run(tmp_path, "resumed", on_step=interrupt)
        assert stopped.stopped and stopped.step == 5 and not (tmp_path / "resumed" / "final").exists()
    data = FakeGraspDataset(SAMPLES)
    resumed, _ = run(tmp_path, "resumed", train_data=data)
    assert resumed.resumed_from == (4 if how == "crash" else 5) and resumed.step == STEPS
    # the resumed run skipped the consumed samples without loading them: steps 5.. read 2 + 1 + 2
    assert len(data.reads) == (5 if how == "crash" else 3)

    a = run_dir_tensors(tmp_path / "straight" / "final" / "model.safetensors")
    b = run_dir_tensors(tmp_path / "resumed" / "final" / "model.safetensors")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    oa = run_dir_tensors(tmp_path / "straight" / "checkpoint" / "optimizer.safetensors")
    ob = run_dir_tensors(tmp_path / "resumed" / "checkpoint" / "optimizer.safetensors")
    assert all(torch.equal(oa[k], ob[k]) for k in oa)
    steps = [int(r["step"]) for r in csv.DictReader(open(tmp_path / "resumed" / "metrics.csv")) if r["loss"]]
    assert steps == sorted(set(steps))  # recomputed steps replaced, not duplicated


def test_a_different_seed_gives_different_weights(tmp_path):
    # the identity above is only meaningful if the weights are sensitive to the random streams
    run(tmp_path, "a", steps=3)
    run(tmp_path, "b", steps=3, seed=6)
    a = run_dir_tensors(tmp_path / "a" / "final" / "model.safetensors")
    b = run_dir_tensors(tmp_path / "b" / "final" / "model.safetensors")
    assert any(not torch.equal(a[k], b[k]) for k in a)


def test_cached_and_uncached_features_train_identically(tmp_path):
    run(tmp_path, "cached", steps=3)
    run(tmp_path, "direct", steps=3, use_cache=False)
    a = run_dir_tensors(tmp_path / "cached" / "final" / "model.safetensors")
    b = run_dir_tensors(tmp_path / "direct" / "final" / "model.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_resume_with_another_config_is_refused(tmp_path):
    run(tmp_path, "run", steps=2)
    with pytest.raises(GraspclipError, match="lr: run has 0.0001, now 0.001"):
        run(tmp_path, "run", steps=4, lr=1e-3)
    extended, _ = run(tmp_path, "run", steps=4)  # more steps is not a different experiment
    assert extended.resumed_from == 2 and extended.step == 4


def test_a_foreign_directory_is_not_overwritten(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "notes.txt").write_text("mine")
    with pytest.raises(GraspclipError, match="not a graspclip run"):
        run(tmp_path, "run", steps=1)


def test_data_loader_workers_do_not_change_the_weights(tmp_path):
    # num_workers may differ between an interrupted run and its resume, so it must not matter
    run(tmp_path, "inline", steps=4)
    run(tmp_path, "workers", steps=4, num_workers=2)
    a = run_dir_tensors(tmp_path / "inline" / "final" / "model.safetensors")
    b = run_dir_tensors(tmp_path / "workers" / "final" / "model.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_moved_run_resumes_but_changed_data_does_not(tmp_path):
    # A run committed to a repository resumes from a fresh clone, where every absolute path differs;
    # a dataset regenerated under the same path is another experiment.
    first, moved = tmp_path / "here" / "data", tmp_path / "there" / "data"
    for d in (first, moved):
        d.mkdir(parents=True)
        (d / "manifest.json").write_text('{"scenes": "the same dataset"}')
    run(tmp_path, "run", steps=2, data=str(first))
    with pytest.raises(GraspclipError, match="data: run has"):
        (moved / "manifest.json").write_text('{"scenes": "another dataset"}')
        run(tmp_path, "run", steps=4, data=str(moved))
    (moved / "manifest.json").write_text('{"scenes": "the same dataset"}')
    resumed, _ = run(tmp_path, "run", steps=4, data=str(moved))
    assert resumed.resumed_from == 2 and resumed.step == 4
    (moved / "manifest.json").write_text('{"scenes": "regenerated"}')
    with pytest.raises(GraspclipError, match="content hash changed"):
        run(tmp_path, "run", steps=6, data=str(moved))
