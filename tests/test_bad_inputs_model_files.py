"""Broken model directories: one table of bad ``config.json`` values, one of bad weights files.

Each row is fed to ``graspclip predict --model DIR`` (one line naming the file and the problem,
exit 1, before the slow model load) and, for weights, to ``GraspCLIP.from_pretrained``. Add a
row to add a case.
"""

import json
import shutil

import pytest

from graspclip.cli import main
from graspclip.errors import GraspclipError
from graspclip.models import graspclip as graspclip_module
from helpers.serve import example, tiny_model_dir

CONFIG_CASES = [  # (name, key, value, words the message must hold)
    ("zero heads", "num_heads", 0, "num_heads must be in 1..1024, got 0"),
    ("text size", "input_size", "abc", "input_size must be an integer, got 'abc'"),
    ("bool size", "input_size", True, "input_size must be an integer, got True"),
    ("float width", "high_dim", 2.5, "high_dim must be an integer, got 2.5"),
    ("huge size", "input_size", 10**9, "input_size must be in 1..2048"),
    ("not a multiple", "input_size", 100, "input_size must be a positive multiple of 32"),
    ("negative beta", "beta", -1, "beta must be >= 0"),
    ("NaN beta", "beta", float("nan"), "beta must be a finite number"),
    ("negative label sigma", "angle_label_sigma", -2.0, "angle_label_sigma must be >= 0"),
    ("text target weight", "target_weight", "high", "target_weight must be a finite number"),
    ("stage dims a number", "stage_dims", 5, "stage_dims must be a list of 2 integers, got 5"),
    ("stage dims a string", "stage_dims", "ab", "stage_dims must be a list of 2 integers, got 'ab'"),
    ("no decoder stages", "decoder_dims", [], "decoder_dims must have 1 to 8 entries, got 0"),
    ("zero upsample", "decoder_upsample", [0, 1, 1], "decoder_upsample must be in 1..8"),
    ("text_norm text", "text_norm", "yes", "text_norm must be true or false"),
    ("codec not an object", "codec", 5, "codec must be an object, got 5"),
    ("zero angle bins", "codec.num_bins", 0, "codec.num_bins must be in 1..3600, got 0"),
    ("text width", "codec.max_width", "wide", "codec.max_width must be a finite number"),
    ("fusion a string", "fusion", "cog", "fusion must be a list of strings"),
    ("unknown key", "colour", "red", "unknown model config keys: ['colour']"),
]
WEIGHTS_CASES = [  # (name, how the weights file is damaged, words the message must hold)
    ("truncated", lambda data: data[: len(data) // 2], "incomplete metadata"),
    ("garbage", lambda data: b"this is not a safetensors file" * 4, "header too large"),
    ("empty", lambda data: b"", "header too small"),
]


@pytest.fixture
def model_copy(tmp_path):
    return shutil.copytree(tiny_model_dir(), tmp_path / "model")


@pytest.fixture
def image(tmp_path):
    path = tmp_path / "scene.png"
    path.write_bytes(example())
    return path


@pytest.fixture
def no_model_load(monkeypatch):
    """The bad file must be found before the model is built (seconds with real encoders)."""
    def refuse(*_args, **_kwargs):
        raise AssertionError("the model was loaded before its files were checked")

    monkeypatch.setattr(graspclip_module.GraspCLIP, "from_pretrained", refuse)


def set_key(config: dict, key: str, value) -> None:
    *parents, last = key.split(".")
    for p in parents:
        config = config[p]
    config[last] = value


def predict_error(model_dir, image, capsys) -> str:
    assert main(["predict", "--model", str(model_dir), "--image", str(image), "--instruction", "pick up the mug"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err and "unexpected error" not in err, err
    return err


@pytest.mark.parametrize("name, key, value, words", CONFIG_CASES, ids=[c[0] for c in CONFIG_CASES])
def test_bad_config_values(name, key, value, words, model_copy, image, no_model_load, capsys):
    path = model_copy / "config.json"
    config = json.loads(path.read_text())
    set_key(config, key, value)
    path.write_text(json.dumps(config))
    err = predict_error(model_copy, image, capsys)
    assert str(path) in err and words in err, err


@pytest.mark.parametrize("name, damage, words", WEIGHTS_CASES, ids=[c[0] for c in WEIGHTS_CASES])
def test_bad_weights_files_cli(name, damage, words, model_copy, image, no_model_load, capsys):
    path = model_copy / "model.safetensors"
    path.write_bytes(damage(path.read_bytes()))
    err = predict_error(model_copy, image, capsys)
    assert str(path) in err and words in err and "SafetensorError" not in err, err


@pytest.mark.parametrize("name, damage, words", WEIGHTS_CASES[:1], ids=[c[0] for c in WEIGHTS_CASES[:1]])
def test_bad_weights_files_python(name, damage, words, model_copy):
    path = model_copy / "model.safetensors"
    path.write_bytes(damage(path.read_bytes()))
    with pytest.raises(GraspclipError) as exc:
        graspclip_module.GraspCLIP.from_pretrained(model_copy)
    assert str(path) in str(exc.value) and words in str(exc.value)
