"""`graspclip train` and `graspclip eval` on the real 64-px reference dataset, with the tiny model."""

from __future__ import annotations

import csv
import json

import pytest
import torch

import graspclip.train.loop as loop
from graspclip.cli import build_parser, main
from graspclip.errors import GraspclipError
from graspclip.evaluate import evaluate
from graspclip.models import GraspCLIP
from test_data_helpers import reference_dataset
from helpers.train import single_thread, tiny_model


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    return reference_dataset(tmp_path_factory)


@pytest.fixture
def tiny_models(monkeypatch, tiny_loading):
    """The CLI builds and loads the tiny model instead of the 224-px offline one."""
    monkeypatch.setattr(loop, "build_model", lambda cfg: tiny_model(cls=GraspCLIP))


def test_train_then_eval_from_the_command_line(ref, tmp_path, tiny_models, capsys):
    run_dir, cache = tmp_path / "run", tmp_path / "cache"
    argv = ["train", "--data", str(ref), "--split", "scene", "--out", str(run_dir), "--steps", "4",
            "--batch-size", "2", "--eval-every", "2", "--checkpoint-every", "2", "--log-every", "1",
            "--cache", str(cache), "--no-progress"]
    assert main(argv) == 0
    assert "trained to step 4/4" in capsys.readouterr().out
    rows = list(csv.DictReader(open(run_dir / "metrics.csv")))
    assert [r["step"] for r in rows if r["val_n"]] == ["2", "4"] and int(rows[-1]["val_n"]) > 0
    assert (run_dir / "best" / "config.json").is_file() and (run_dir / "final" / "model.safetensors").is_file()

    assert main(argv) == 0  # the same command on a finished run: nothing to do
    assert main(["train", "--out", str(run_dir), "--steps", "5", "--no-progress"]) == 0  # resume, extended
    assert json.loads((run_dir / "summary.json").read_text())["resumed_from"] == 4
    assert main(["train", "--out", str(run_dir), "--split", "instance"]) == 1  # another experiment
    assert "split: run has 'scene', now 'instance'" in capsys.readouterr().err

    assert main(["eval", "--model", str(run_dir / "final"), "--data", str(ref), "--split", "scene", "--json",
                 "--cache", str(cache)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["side"] == "test" and report["n"] == int(rows[-1]["val_n"])
    assert set(report["breakdown"]) >= {"kind", "task"}

    size = json.loads((run_dir / "final" / "config.json").read_text())["input_size"]
    assert main(["eval", "--model", str(run_dir / "final"), "--data", str(ref), "--split", "scene", "--json",
                 "--cache", str(cache), "--input-size", str(2 * size)]) == 0  # the same network fed larger images
    assert json.loads(capsys.readouterr().out)["n"] == report["n"]
    assert main(["eval", "--model", str(run_dir / "final"), "--data", str(ref), "--input-size", "33"]) == 1
    assert "input_size must be a positive multiple of 32, got 33" in capsys.readouterr().err


def test_evaluate_reads_a_dataset_directory_in_the_models_frame(ref):
    model = tiny_model(cls=GraspCLIP)
    report = evaluate(model, ref, "instance", templates="heldout", top_k=2)
    assert report.n > 0 and report.templates == "heldout" and report.split == "instance"


def test_init_fine_tunes_a_saved_model_and_refuses_contradicting_options(tmp_path, tiny_loading):
    from graspclip.train import TrainConfig, build_model

    trained = tiny_model(seed=3, cls=GraspCLIP)
    trained.save_pretrained(tmp_path / "model")
    start = build_model(TrainConfig(init=str(tmp_path / "model")))
    assert all(torch.equal(v, trained.trainable_state_dict()[k]) for k, v in start.trainable_state_dict().items())
    assert start.config.to_dict() == trained.config.to_dict()
    with pytest.raises(GraspclipError, match="fusion"):
        build_model(TrainConfig(init=str(tmp_path / "model"), fusion=("fag",)))


def test_init_at_another_input_size_keeps_the_weights_and_never_shares_cached_features(tmp_path, tiny_loading):
    from graspclip.train import TrainConfig, build_model
    from graspclip.train.cache import encoder_identity

    tiny_model(seed=3, cls=GraspCLIP).save_pretrained(tmp_path / "model")
    start = build_model(TrainConfig(init=str(tmp_path / "model")))
    larger = build_model(TrainConfig(init=str(tmp_path / "model"), model_options={"input_size": 96}))
    assert (larger.config.input_size, larger.config.map_size) == (96, 48)
    assert all(torch.equal(v, start.trainable_state_dict()[k]) for k, v in larger.trainable_state_dict().items())
    assert encoder_identity(larger) != encoder_identity(start)  # the cache keys on the input size


def test_a_fresh_model_takes_another_decoder_and_its_maps_follow_the_upsampling():
    from graspclip.models.decoder import DecoderBlock
    from graspclip.train import TrainConfig, build_model

    one = build_model(TrainConfig(model_options={"decoder_dims": [16], "decoder_upsample": [1]}))
    assert len([m for m in one.decoder.modules() if isinstance(m, DecoderBlock)]) == 1
    assert (one.config.decoder_dims, one.config.map_size) == ((16,), one.config.input_size // 2)
    up = build_model(TrainConfig(model_options={"decoder_dims": [16, 8], "decoder_upsample": [2, 1]}))
    assert up.config.map_size == up.config.input_size and up.decoder.quality.in_channels == 8
    with pytest.raises(GraspclipError, match="same, non-zero length"):
        build_model(TrainConfig(model_options={"decoder_dims": [16]}))  # the preset's upsampling has three


def test_init_with_a_new_decoder_keeps_the_fusion_and_trains_the_decoder_afresh(tmp_path, tiny_loading):
    from graspclip.models.decoder import DecoderBlock
    from graspclip.train import TrainConfig, build_model

    trained = tiny_model(seed=3, cls=GraspCLIP)
    trained.save_pretrained(tmp_path / "model")
    start = build_model(TrainConfig(init=str(tmp_path / "model"), reinit=("decoder",),
                                    model_options={"decoder_dims": [8], "decoder_upsample": [2]}))
    assert len([m for m in start.decoder.modules() if isinstance(m, DecoderBlock)]) == 1
    assert start.config.map_size == start.config.input_size  # stride 2, upsampled x2
    old = trained.trainable_state_dict()
    kept = {k: v for k, v in start.trainable_state_dict().items() if not k.startswith("decoder.")}
    assert kept and all(torch.equal(v, old[k]) for k, v in kept.items())
    maps = start.forward_features(start.encode_visual(torch.rand(1, 3, start.config.input_size,
                                                                 start.config.input_size)),
                                  start.encode_text(["use the mug to pour water"]))
    assert maps["quality"].shape[-1] == start.config.map_size


def test_a_new_decoder_trains_alone_under_a_frozen_fusion(ref, tmp_path, tiny_loading, capsys):
    from safetensors.torch import load_file

    trained = tiny_model(seed=3, cls=GraspCLIP)
    trained.save_pretrained(tmp_path / "model")
    run_dir = tmp_path / "run"
    argv = ["train", "--data", str(ref), "--split", "scene", "--out", str(run_dir), "--steps", "3",
            "--batch-size", "2", "--no-eval", "--no-progress", "--cache", str(tmp_path / "cache"),
            "--init", str(tmp_path / "model"), "--reinit", "decoder", "--freeze", "fusion",
            "--model-option", "decoder_dims=[8]", "--model-option", "decoder_upsample=[1]", "--lr", "1e-2"]
    assert main(argv) == 0, capsys.readouterr().err
    old, new = trained.trainable_state_dict(), load_file(str(run_dir / "final" / "model.safetensors"))
    fusion = [k for k in new if k.startswith("fusion.")]
    assert fusion and all(torch.equal(new[k], old[k]) for k in fusion)  # kept exactly
    assert json.loads((run_dir / "final" / "config.json").read_text())["decoder_dims"] == [8]
    assert main(argv[:-2] + ["--freeze", "decoder"]) == 1  # another experiment, and both names the decoder
    assert main(["train", "--data", str(ref), "--out", str(tmp_path / "r2"), "--freeze", "fusion"]) == 1
    assert "--freeze keeps modules of an --init model" in capsys.readouterr().err


def test_cli_options_layer_over_config_file_and_saved_run(tmp_path):
    from graspclip.commands.train import build_config

    (tmp_path / "c.yaml").write_text("data: D\nsplit: instance\nlr: 3.0e-4\nsteps: 10\n")
    parser = build_parser()
    cfg = build_config(parser.parse_args(["train", "--config", str(tmp_path / "c.yaml"), "--out", "R",
                                          "--steps", "20", "--fusion", "cog", "cog", "--no-cache", "--no-eval"]))
    assert (cfg.split, cfg.lr, cfg.steps, cfg.fusion) == ("instance", 3e-4, 20, ("cog", "cog"))
    assert not cfg.use_cache and not cfg.validation
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.json").write_text(cfg.to_json())
    again = build_config(parser.parse_args(["train", "--out", str(run_dir)]))  # resume: the run's own options
    assert again.resume_mismatches(cfg) == [] and again.lr == 3e-4
