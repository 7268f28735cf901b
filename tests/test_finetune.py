"""Fine-tuning on an imported dataset (issue #8): mixing generated data in, exact resume, eval numbers.

The imported data is the tiny Cornell fixture (tests/test_import_sources.py, the published layout,
640 x 480 images), the generated data the shared 64-px reference dataset, the model the tiny
stand-in of tests/helpers/train.py (a training step takes milliseconds).
"""

from __future__ import annotations

import json
import math

import pytest
import torch

from graspclip.cli import main
from graspclip.data.importers import import_dataset
from graspclip.errors import GraspclipError
from graspclip.evaluate import evaluate
from graspclip.maps import GraspMapCodec
from graspclip.models import GraspCLIP
from graspclip.train import TrainConfig, Trainer
from graspclip.train.sampler import MIXED_IN, MixedDataset, ResumableSampler, mix_count
from test_data_helpers import reference_dataset
from test_import_sources import CORNELL_IMAGES, make_cornell
from helpers.train import INPUT, FakeGraspDataset, run_dir_tensors, single_thread, tiny_model

SPLIT = "image_wise"
MIX_RATIO = 0.4  # 3 Cornell training images -> round(3 * 0.4 / 0.6) = 2 generated samples per epoch
# Cornell's 640-px images are 64 px wide in the tiny model's input (scale 0.1): jaws of ~22 px become
# ~2.2 px, openings up to 320 px at most 32 px. The shared cpu-preset codec's 14-px jaw could never
# reach IoU > 0.25 with a 2-px ground truth.
CORNELL_CODEC = GraspMapCodec(max_width=INPUT / 2, jaw_height=2.2, peak_min_distance=INPUT / 8,
                              quality_sigma=1.0, width_sigma=0.5)
FIT_STEPS, FIT_LR = 200, 3e-3  # enough to fit the 3 training images for every model seed tried (0-7)


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield


@pytest.fixture(scope="module")
def cornell(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cornell")
    import_dataset("cornell", make_cornell(tmp / "src", with_object_map=True), tmp / "ds", seed=0)
    return tmp / "ds"


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    return reference_dataset(tmp_path_factory)


def config(tmp_path, name, data, **options) -> TrainConfig:
    values = dict(data=str(data), split=SPLIT, out=str(tmp_path / name), batch_size=2, checkpoint_every=2,
                  log_every=1, validation=False, cache=str(tmp_path / "cache"), seed=3)
    return TrainConfig(**{**values, **options})


# ---- the mixture ---------------------------------------------------------------------------
def test_mix_ratio_draws_the_right_share_of_generated_samples():
    primary, extra = FakeGraspDataset(10, with_maps=False), FakeGraspDataset(7, with_maps=False)
    mixed = MixedDataset(primary, extra, 0.3, seed=5)
    assert mixed.per_epoch == mix_count(10, 0.3) == 4 and len(mixed) == 14  # 4 / 14 = 0.29 ~ 0.3
    sampler = ResumableSampler(len(mixed), seed=5)
    drawn = []
    for epoch in range(3):
        sampler.set_epoch(epoch)
        mixed.set_epoch(epoch)
        items = [mixed[i] for i in sampler]
        assert sum(it["meta"][MIXED_IN] for it in items) == 4
        assert sorted(it["meta"]["sample_id"] for it in items if not it["meta"][MIXED_IN]) == list(range(10))
        drawn += [mixed.locate(i)[1] for i in range(10, 14)]
    assert extra.epoch == primary.epoch == 2  # set_epoch reaches both (fresh instructions each epoch)
    assert sorted(drawn[:7]) == list(range(7))  # every generated sample once before any repeats
    again = MixedDataset(primary, extra, 0.3, seed=5)
    assert [again.locate(i, epoch=e)[1] for e in range(3) for i in range(10, 14)] == drawn  # seeded
    other = MixedDataset(primary, extra, 0.3, seed=6)
    assert [other.locate(i, epoch=e)[1] for e in range(3) for i in range(10, 14)] != drawn
    for ratio, share in ((0.1, 0.1), (0.5, 0.5), (0.75, 0.75)):
        m = MixedDataset(FakeGraspDataset(100, with_maps=False), extra, ratio)
        assert abs(m.per_epoch / len(m) - share) < 0.01
    assert len(MixedDataset(primary, extra, 0.0)) == 10


def test_mixed_real_datasets_give_one_frame(cornell, generated, tmp_path):
    from graspclip.train.build import open_dataset

    model = tiny_model(cls=GraspCLIP)
    cfg = config(tmp_path, "run", cornell, mix_data=str(generated), mix_ratio=MIX_RATIO).resolved().validate()
    train = open_dataset(cfg, model, "train")
    assert isinstance(train, MixedDataset) and len(train) == 3 + 2
    items = [train[i] for i in range(len(train))]
    assert [it["meta"][MIXED_IN] for it in items] == [False] * 3 + [True] * 2
    for it in items:  # imported 640 x 480 and generated 64 x 64 scenes, both letterboxed into the input
        assert it["image"].shape == (3, INPUT, INPUT) and it["maps"]["quality"].shape == (1, INPUT // 2, INPUT // 2)
    assert items[0]["letterbox"].region == (0, 8, INPUT, 48) and items[-1]["letterbox"].region == (0, 0, INPUT, INPUT)
    assert items[0]["meta"]["kind"] == "task_agnostic" and items[-1]["meta"]["kind"] in ("object", "task_only")
    assert not isinstance(open_dataset(cfg, model, "test"), MixedDataset)  # validation: the imported test side


def test_mix_options_are_checked(cornell, generated, tmp_path):
    def check(match, **options):
        with pytest.raises(GraspclipError, match=match):
            config(tmp_path, "run", cornell, **options).validate()

    check(r"mix_ratio \(--mix-ratio\) must be in \[0, 1\)", mix_data=str(generated), mix_ratio=1.0)
    check(r"must be in \[0, 1\)", mix_data=str(generated), mix_ratio=-0.1)
    check("needs a dataset to mix in", mix_ratio=0.2)
    check("needs --mix-ratio", mix_data=str(generated))
    check(f"--mix-data {tmp_path / 'nothing'} is not a dataset", mix_data=str(tmp_path / "nothing"), mix_ratio=0.2)
    check("--mix-split: unknown split 'image_wise'", mix_data=str(generated), mix_ratio=0.2, mix_split=SPLIT)
    check("--split: unknown split 'scene' for --data .*; it has image_wise, object_wise", split="scene")
    config(tmp_path, "run", cornell, split="object_wise", mix_data=str(generated), mix_ratio=0.2).validate()


# ---- training ------------------------------------------------------------------------------
class Interrupt(Exception):
    """Stands in for a crash after some step."""


def test_resumed_mixed_run_equals_an_uninterrupted_one(cornell, generated, tmp_path):
    def run(name, on_step=None, **options):
        cfg = config(tmp_path, name, cornell, **{"steps": 7, "mix_data": str(generated), "mix_ratio": MIX_RATIO,
                                                 **options})
        return Trainer(cfg, model=tiny_model(seed=0), progress=False, on_step=on_step).run()

    straight = run("straight")

    def crash(trainer, step):
        if step == 5:  # after the checkpoint of step 4, in the second epoch (3 steps of batch 2 each)
            raise Interrupt

    with pytest.raises(Interrupt):
        run("resumed", on_step=crash)
    resumed = run("resumed")
    assert resumed.resumed_from == 4 and resumed.step == straight.step == 7
    for name in ("final/model.safetensors", "checkpoint/optimizer.safetensors"):
        a, b = run_dir_tensors(tmp_path / "straight" / name), run_dir_tensors(tmp_path / "resumed" / name)
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a), name
    with pytest.raises(GraspclipError, match="mix_ratio: run has 0.4, now 0.2"):
        run("resumed", steps=9, mix_ratio=0.2)  # another mixture is another experiment


@pytest.mark.slow  # trains to a better metric, ~17 s
def test_fine_tuning_improves_the_training_metric(cornell, tmp_path):
    model = tiny_model(seed=0, cls=GraspCLIP, codec=CORNELL_CODEC.to_dict())
    before = evaluate(model, cornell, SPLIT, side="train", top_k=1)
    cfg = config(tmp_path, "run", cornell, steps=FIT_STEPS, batch_size=3, lr=FIT_LR, checkpoint_every=0, log_every=50)
    result = Trainer(cfg, model=model, progress=False).run()
    after = evaluate(model, cornell, SPLIT, side="train", top_k=1)
    assert result.step == FIT_STEPS and before.n == after.n == 3
    assert after.success.rate > before.success.rate
    assert after.pixel["success"].rate > before.pixel["success"].rate


def test_cli_fine_tunes_a_saved_model_with_generated_data_mixed_in(cornell, generated, tmp_path, tiny_loading,
                                                                   capsys):
    tiny_model(seed=1, cls=GraspCLIP).save_pretrained(tmp_path / "model")
    run_dir, cache = tmp_path / "run", tmp_path / "cache"
    argv = ["train", "--init", str(tmp_path / "model"), "--data", str(cornell), "--split", SPLIT,
            "--mix-data", str(generated), "--mix-ratio", str(MIX_RATIO), "--out", str(run_dir), "--steps", "3",
            "--batch-size", "2", "--cache", str(cache), "--no-progress", "--threads", "1"]
    assert main(argv) == 0
    assert "trained to step 3/3" in capsys.readouterr().out
    saved = json.loads((run_dir / "config.json").read_text())
    assert (saved["mix_ratio"], saved["mix_split"], saved["split"]) == (MIX_RATIO, "scene", SPLIT)
    assert main(["train", "--out", str(run_dir), "--mix-ratio", "0.2"]) == 1  # resume with another ratio
    assert "mix_ratio: run has 0.4, now 0.2" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "x"), "--data", str(cornell), "--split", SPLIT,
                 "--mix-data", str(tmp_path / "missing"), "--mix-ratio", "0.3"]) == 1
    assert "is not a dataset" in capsys.readouterr().err

    for split in ("image_wise", "object_wise"):
        assert main(["eval", "--model", str(run_dir / "final"), "--data", str(cornell), "--split", split, "--json",
                     "--cache", str(cache)]) == 0
        report = json.loads(capsys.readouterr().out)
        assert report["split"] == split and report["n"] > 0
        pixel = report["grconvnet"]
        assert pixel["protocol"]["frame"] == "the image's own pixels"
        for key in ("success", "j_at_5"):
            assert 0.0 <= pixel[key]["rate"] <= 1.0 and pixel[key]["n"] == report["n"]
    assert main(["eval", "--model", str(run_dir / "final"), "--data", str(cornell), "--split", "scene"]) == 1
    assert "unknown split 'scene'" in capsys.readouterr().err


# ---- the GR-ConvNet-comparable metric --------------------------------------------------------
def test_pixel_iou_success_in_the_images_own_frame(cornell):
    from graspclip.evaluate import grconvnet_success
    from graspclip.grasp import Grasp

    gt = CORNELL_IMAGES[101][0][0]  # 55 x 22 px at (330, 235)
    assert grconvnet_success(Grasp(gt.x, gt.y, gt.theta, gt.width, 5.0), [gt], (480, 640))  # jaw redrawn: w / 2
    assert not grconvnet_success(Grasp(gt.x, gt.y, gt.theta + math.radians(31), gt.width, 22), [gt], (480, 640))
    assert not grconvnet_success(Grasp(gt.x + 60, gt.y, gt.theta, gt.width, 22), [gt], (480, 640))

    report = evaluate(tiny_model(cls=GraspCLIP), cornell, "object_wise", top_k=2)  # imported: on by default
    assert report.pixel_frame == "original" and set(report.to_dict()["grconvnet"]) == {"success", "j_at_2",
                                                                                        "protocol"}
    assert 0.0 <= report.pixel["success"].rate <= report.pixel["j_at_k"].rate <= 1.0
    assert "GR-ConvNet-comparable" in report.format()
    assert evaluate(tiny_model(cls=GraspCLIP), cornell, "object_wise", top_k=2, pixel_iou=False).pixel is None


def test_validation_uses_the_val_side_where_a_split_has_one(cornell, generated, tmp_path):
    """Picking RUN/best must never look at the test side when the dataset offers a val side."""
    from graspclip.data.importers import import_dataset as do_import
    from graspclip.train.build import validation_side
    from test_import_sources import make_ocid_vlg

    do_import("ocid-vlg", make_ocid_vlg(tmp_path / "src"), tmp_path / "ocid")
    assert validation_side(config(tmp_path, "a", tmp_path / "ocid", split="unique")) == "val"
    assert validation_side(config(tmp_path, "b", cornell)) == "test"
    assert validation_side(config(tmp_path, "c", generated, split="scene")) == "test"
    other_seed = dict(split="scene", val_data=str(generated))
    assert validation_side(config(tmp_path, "d", generated, **other_seed)) == "test"
    assert validation_side(config(tmp_path, "e", generated, val_side="train", **other_seed).validate()) == "train"
    with pytest.raises(GraspclipError, match="--val-side train needs --val-data"):
        config(tmp_path, "f", generated, split="scene", val_side="train").validate()
