"""`graspclip predict` end to end on a saved (untrained, seeded) model."""

import json

import numpy as np
import pytest
from PIL import Image

from graspclip.cli import main


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    import torch

    from graspclip.models.graspclip import GraspCLIP, ModelConfig

    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("model")
    GraspCLIP(ModelConfig.from_preset("cpu", encoder="random")).save_pretrained(path)
    return path


@pytest.fixture()
def image_path(tmp_path):
    rng = np.random.default_rng(0)
    path = tmp_path / "scene.png"
    Image.fromarray(rng.integers(0, 255, (120, 200, 3), dtype=np.uint8)).save(path)  # not square
    return path


def test_json_and_overlay(model_dir, image_path, tmp_path, capsys):
    out = tmp_path / "overlay.png"
    code = main(["predict", "--model", str(model_dir), "--image", str(image_path), "--instruction",
                 "use the knife to cut the apple", "--top-k", "3", "--json", "--out", str(out)])
    assert code == 0
    grasps = json.loads(capsys.readouterr().out)["grasps"]
    assert 1 <= len(grasps) <= 3
    assert all(set(g) == {"x", "y", "theta", "width", "height", "score"} for g in grasps)
    assert [g["score"] for g in grasps] == sorted((g["score"] for g in grasps), reverse=True)
    # In the input image's pixels (not the letterboxed model input).
    assert all(0 <= g["x"] < 200 and 0 <= g["y"] < 120 for g in grasps)
    assert Image.open(out).size == (200, 120)


@pytest.mark.parametrize("argv, message", [
    (["--image", "missing.png", "--instruction", "cut"], "no such image"),
    (["--instruction", "   "], "instruction"),
    (["--instruction", "cut", "--top-k", "0"], "top-k"),
])
def test_bad_input_is_one_line(model_dir, image_path, argv, message, capsys):
    if "--image" not in argv:
        argv = ["--image", str(image_path), *argv]
    assert main(["predict", "--model", str(model_dir), *argv]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err.lower() and "Traceback" not in err


def test_second_look_reorders_the_same_candidates(model_dir, image_path, tmp_path, capsys):
    import shutil

    import torch

    from graspclip.models.graspclip import GraspCLIP
    from graspclip.models.second_look import SecondLook, SecondLookConfig, feature_dim

    model = GraspCLIP.from_pretrained(model_dir)
    with_look = tmp_path / "model"
    shutil.copytree(model_dir, with_look)
    torch.manual_seed(0)
    look = SecondLook(SecondLookConfig(categories=["a", "b", "c"], top_k=3, beta=5.0),
                      feature_dim(model.encoder.channels), model.encoder.sentence_dim)
    look.save_pretrained(with_look)
    argv = ["predict", "--model", str(with_look), "--image", str(image_path), "--instruction", "cut", "--json"]
    assert main(argv + ["--top-k", "3"]) == 0
    plain = json.loads(capsys.readouterr().out)["grasps"]
    assert main(argv + ["--top-k", "3", "--second-look"]) == 0
    second = json.loads(capsys.readouterr().out)["grasps"]
    assert sorted(g["x"] for g in second) == sorted(g["x"] for g in plain)
    assert main(argv + ["--top-k", "1", "--second-look"]) == 0
    assert json.loads(capsys.readouterr().out)["grasps"][0] == second[0]  # top-1 is the rerank of the top 3


def test_second_look_without_one_is_one_line(model_dir, image_path, capsys):
    code = main(["predict", "--model", str(model_dir), "--image", str(image_path), "--instruction", "cut",
                 "--second-look"])
    assert code == 1
    err = capsys.readouterr().err
    assert "has no second look" in err and err.count("\n") == 1
