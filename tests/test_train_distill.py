"""`--distill MODEL`: a trained model's maps as a second target (graspclip.train.distill)."""

from __future__ import annotations

import csv
import json

import pytest
import torch

from graspclip.cli import main
from graspclip.errors import GraspclipError
from graspclip.models import GraspCLIP
from graspclip.train.distill import TEACHER_PIXEL_MIN, Teacher
from helpers.train import single_thread, tiny_model
from test_data_helpers import reference_dataset


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    return reference_dataset(tmp_path_factory)


def _step_inputs(model: GraspCLIP, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    size, maps = model.config.input_size, model.config.map_size
    visual = model.encode_visual(torch.rand(2, 3, size, size, generator=g))
    text = model.encode_text(["use the knife to cut", "pick up the mug"])
    grasp_pixels = torch.zeros(2, maps, maps, dtype=torch.bool)
    grasp_pixels[0, 5, 7] = grasp_pixels[1, 10, 3] = True
    return visual, text, grasp_pixels


def _head_grads(student: GraspCLIP, teacher: Teacher, seed: int = 0) -> dict[str, float]:
    student.train()
    visual, text, grasp_pixels = _step_inputs(student, seed)
    outputs = student.forward_features(visual, text, grasp_pixels)
    student.zero_grad()
    teacher.loss(student, outputs, teacher.targets(visual, text, grasp_pixels)).backward()
    return {h: float(getattr(student.decoder, h).weight.grad.abs().max()) for h in ("quality", "width", "angle")}


def test_a_student_equal_to_its_teacher_gets_no_pull_on_quality_and_width(tmp_path, tiny_loading):
    tiny_model(seed=3, cls=GraspCLIP).save_pretrained(tmp_path / "teacher")
    student = GraspCLIP.from_pretrained(tmp_path / "teacher")
    teacher = Teacher.load(str(tmp_path / "teacher"), student, weight=1.0)
    same = _head_grads(student, teacher)
    assert same["quality"] < 1e-6 and same["width"] < 1e-6  # soft BCE's gradient is sigma(s) - sigma(t)
    other = _head_grads(tiny_model(seed=4, cls=GraspCLIP), teacher)
    assert other["quality"] > 1e-4 and other["width"] > 1e-4 and other["angle"] > 1e-4


def test_a_teacher_without_its_quality_map_pulls_on_the_rectangle_only(tmp_path, tiny_loading):
    tiny_model(seed=3, cls=GraspCLIP).save_pretrained(tmp_path / "teacher")
    other = tiny_model(seed=4, cls=GraspCLIP)
    grads = _head_grads(other, Teacher.load(str(tmp_path / "teacher"), other, weight=1.0, quality_weight=0.0))
    assert grads["quality"] == 0.0 and grads["width"] > 1e-4 and grads["angle"] > 1e-4
    half = _head_grads(other, Teacher.load(str(tmp_path / "teacher"), other, weight=1.0, quality_weight=0.5))
    full = _head_grads(other, Teacher.load(str(tmp_path / "teacher"), other, weight=1.0))
    assert half["quality"] == pytest.approx(full["quality"] / 2, rel=1e-5)
    assert half["angle"] == pytest.approx(full["angle"], rel=1e-6)


def test_the_teachers_pixels_are_its_grasp_like_ones_and_the_labelled_ones(tmp_path, tiny_loading):
    tiny_model(seed=3, cls=GraspCLIP).save_pretrained(tmp_path / "teacher")
    student = tiny_model(seed=4, cls=GraspCLIP)
    teacher = Teacher.load(str(tmp_path / "teacher"), student, weight=2.0)
    visual, text, grasp_pixels = _step_inputs(student)
    targets = teacher.targets(visual, text, grasp_pixels)
    pixels = targets["pixels"]
    assert bool(pixels[grasp_pixels].all())
    assert torch.equal(pixels & ~grasp_pixels, (targets["quality"][:, 0] >= TEACHER_PIXEL_MIN) & ~grasp_pixels)
    n = int(pixels.sum())
    assert targets["angle"].shape == (n, student.codec.num_bins) and targets["width"].shape == (n,)
    assert float(targets["angle"].min()) >= 0 and float(targets["angle"].max()) <= 1


def test_a_teacher_of_another_map_size_is_refused(tmp_path, tiny_loading):
    tiny_model(seed=3, cls=GraspCLIP, decoder_upsample=(2,), map_size=64).save_pretrained(tmp_path / "teacher")
    with pytest.raises(GraspclipError, match="map_size 64 .the run's model has 32"):
        Teacher.load(str(tmp_path / "teacher"), tiny_model(seed=4, cls=GraspCLIP), weight=1.0)


def test_distill_trains_logs_its_term_and_resumes(ref, tmp_path, tiny_loading, capsys):
    from safetensors.torch import load_file

    teacher = tiny_model(seed=3, cls=GraspCLIP)
    teacher.save_pretrained(tmp_path / "teacher")
    run_dir = tmp_path / "run"
    argv = ["train", "--data", str(ref), "--split", "scene", "--out", str(run_dir), "--steps", "3",
            "--batch-size", "2", "--no-eval", "--no-progress", "--log-every", "1", "--cache", str(tmp_path / "cache"),
            "--init", str(tmp_path / "teacher"), "--reinit", "decoder", "--freeze", "fusion",
            "--distill", str(tmp_path / "teacher"), "--distill-weight", "2", "--lr", "1e-2"]
    assert main(argv) == 0, capsys.readouterr().err
    rows = list(csv.DictReader(open(run_dir / "metrics.csv")))
    assert rows and all(float(r["loss_distill"]) > 0 for r in rows)
    assert json.loads((run_dir / "inputs.json").read_text())["distill"]  # a retrained teacher blocks a resume
    new = load_file(str(run_dir / "final" / "model.safetensors"))
    old = teacher.trainable_state_dict()
    assert not torch.equal(new["decoder.quality.weight"], old["decoder.quality.weight"])
    assert main([a if a != "3" else "4" for a in argv]) == 0  # the same run, one step further
    assert json.loads((run_dir / "summary.json").read_text())["resumed_from"] == 3
    weight = argv.index("--distill-weight") + 1
    assert main(argv[:weight] + ["3"] + argv[weight + 1:]) == 1  # another weight: another experiment
    err = capsys.readouterr().err
    assert "distill_weight: run has 2.0, now 3.0" in err and "batch_size" not in err


def test_distill_weight_without_a_teacher_is_refused(ref, tmp_path, capsys):
    assert main(["train", "--data", str(ref), "--out", str(tmp_path / "r"), "--distill-weight", "2"]) == 1
    assert "--distill-weight weighs the --distill term" in capsys.readouterr().err


def test_distill_quality_weight_without_a_teacher_is_refused(ref, tmp_path, capsys):
    assert main(["train", "--data", str(ref), "--out", str(tmp_path / "r"), "--distill-quality-weight", "0"]) == 1
    assert "--distill-quality-weight weighs the teacher's quality map" in capsys.readouterr().err
