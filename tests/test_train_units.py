"""Unit tests of the training pieces: config, sampler, RNG, checkpoint files, feature cache."""

from __future__ import annotations

import json
import random

import numpy as np
import pytest
import torch

from graspclip.errors import GraspclipError
from graspclip.train.cache import FeatureCache
from graspclip.train.checkpoint import (find_checkpoint, flatten_optimizer, replace_directory,
                                        unflatten_optimizer)
from graspclip.train.config import TrainConfig
from graspclip.train.rng import capture_rng, preserved_rng, restore_rng
from graspclip.train.sampler import ResumableSampler
from helpers.train import FakeGraspDataset, single_thread, tiny_model


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield


# ---- config -----------------------------------------------------------------------------------
def test_config_roundtrips_json_and_yaml(tmp_path):
    cfg = TrainConfig(data="d", out="r", fusion=("cog", "cog"), steps=7, lr=3e-4)
    (tmp_path / "c.json").write_text(cfg.to_json())
    (tmp_path / "c.yaml").write_text("data: d\nout: r\nfusion: [cog, cog]\nsteps: 7\nlr: 3.0e-4\n")
    assert TrainConfig.load(tmp_path / "c.json") == cfg
    assert TrainConfig.load(tmp_path / "c.yaml") == cfg


def test_config_rejects_unknown_keys_and_bad_values(tmp_path):
    (tmp_path / "c.json").write_text(json.dumps({"data": "d", "learning_rate": 1}))
    with pytest.raises(GraspclipError, match="learning_rate"):
        TrainConfig.load(tmp_path / "c.json")
    with pytest.raises(GraspclipError, match="batch_size"):
        TrainConfig(data="d", out="r", batch_size=0).validate()
    with pytest.raises(GraspclipError, match="split"):
        TrainConfig(data="d", out="r", split="nope").validate()
    with pytest.raises(GraspclipError, match="--data"):
        TrainConfig(out="r").validate()
    with pytest.raises(GraspclipError, match="ground_skip must be true or false"):
        TrainConfig(data="d", out="r", model_options={"ground_skip": 1}).validate()
    TrainConfig(data="d", out="r", model_options={"ground_skip": True, "object_weight": 0.5}).validate()
    TrainConfig(data="d", out="r", model_options={"input_size": 320}).validate()


def test_resume_mismatch_ignores_runtime_fields_only():
    saved = TrainConfig(data="d", out="r", steps=10, lr=1e-4)
    assert saved.resume_mismatches(TrainConfig(data="d", out="r2", steps=99, log_every=1, num_workers=3)) == []
    problems = saved.resume_mismatches(TrainConfig(data="d", out="r", steps=10, lr=1e-3, seed=1))
    assert [p.split(":")[0] for p in problems] == ["lr", "seed"]


# ---- sampler ----------------------------------------------------------------------------------
def test_sampler_shards_cover_everything_and_reshuffle_per_epoch():
    shards = [ResumableSampler(7, seed=3, rank=r, world_size=2) for r in range(2)]
    assert all(len(s) == 4 for s in shards)  # 7 padded to 8
    assert set(shards[0].epoch_order(0)) | set(shards[1].epoch_order(0)) == set(range(7))
    assert shards[0].epoch_order(0) != shards[0].epoch_order(1)


def test_sampler_resumes_mid_epoch():
    s = ResumableSampler(10, seed=1)
    s.set_epoch(2)
    full = list(s)
    s.set_epoch(2, start=4)
    assert list(s) == full[4:] and len(s) == 6


# ---- RNG and checkpoint files -----------------------------------------------------------------
def test_rng_capture_restore_and_preserve():
    state = capture_rng()
    expected = (torch.rand(3), np.random.rand(), random.random())
    restore_rng(*state)
    again = (torch.rand(3), np.random.rand(), random.random())
    assert torch.equal(expected[0], again[0]) and expected[1:] == again[1:]
    before = torch.rand(1)
    restore_rng(*state)
    torch.rand(3), np.random.rand(), random.random()  # the same three draws as above
    with preserved_rng():
        torch.rand(100), np.random.rand(5)
    assert torch.equal(torch.rand(1), before)


def test_optimizer_state_flattens_to_tensors_and_json_and_back():
    p = torch.nn.Parameter(torch.randn(4))
    opt = torch.optim.Adam([p], lr=1e-3, betas=(0.8, 0.9))
    p.sum().backward()
    opt.step()
    tensors, meta = flatten_optimizer(opt.state_dict())
    assert set(tensors) == {"state.0.step", "state.0.exp_avg", "state.0.exp_avg_sq"}
    meta = json.loads(json.dumps(meta))  # it must survive JSON
    fresh = torch.optim.Adam([torch.nn.Parameter(torch.zeros(4))], lr=1e-3, betas=(0.8, 0.9))
    restored = unflatten_optimizer(tensors, meta, fresh.state_dict())
    fresh.load_state_dict(restored)
    assert fresh.param_groups[0]["betas"] == (0.8, 0.9)
    assert torch.equal(fresh.state_dict()["state"][0]["exp_avg"], opt.state_dict()["state"][0]["exp_avg"])


def test_replace_directory_keeps_a_whole_checkpoint(tmp_path):
    for n in (1, 2):
        tmp = tmp_path / "checkpoint.tmp"
        tmp.mkdir()
        (tmp / "state.json").write_text(str(n))
        replace_directory(tmp, tmp_path / "checkpoint")
    assert (tmp_path / "checkpoint" / "state.json").read_text() == "2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint"]
    # a crash between "old steps aside" and "new moves in" leaves only checkpoint.old: still found
    (tmp_path / "checkpoint").rename(tmp_path / "checkpoint.old")
    assert find_checkpoint(tmp_path) == tmp_path / "checkpoint.old"


# ---- feature cache ----------------------------------------------------------------------------
def _batch(n=3):
    ds = FakeGraspDataset(n)
    return torch.stack([ds[i]["image"] for i in range(n)]), [ds[i]["instruction"] for i in range(n)]


def test_cache_serves_the_encoders_outputs_and_computes_each_once(tmp_path):
    model = tiny_model()
    images, texts = _batch()
    cache = FeatureCache(model, tmp_path)
    first, text = cache.visual(images), cache.text(texts)
    direct = model.encode_visual(images)
    assert torch.equal(first.high, direct.high) and torch.equal(first.low, direct.low)
    assert torch.equal(text.tokens, model.encode_text(texts).tokens)
    assert cache.stats["visual"].misses == 3 and cache.stats["visual"].hits == 0
    # a new process (new cache object, empty RAM) reads the files; a changed pixel is a new key
    again = FeatureCache(model, tmp_path)
    assert torch.equal(again.visual(images).mid, direct.mid)
    assert again.stats["visual"].hits == 3 and again.stats["visual"].misses == 0
    images[0, 0, 0, 0] += 0.01
    again.visual(images)
    assert again.stats["visual"].misses == 1


def test_cache_keys_depend_on_the_encoder_weights(tmp_path):
    images, _ = _batch(1)
    FeatureCache(tiny_model(seed=0), tmp_path).visual(images)
    other = FeatureCache(tiny_model(seed=1), tmp_path)  # same names and preset, other weights
    other.visual(images)
    assert other.stats["visual"].misses == 1


def test_corrupt_cache_file_is_recomputed(tmp_path):
    model = tiny_model()
    images, _ = _batch(1)
    FeatureCache(model, tmp_path).visual(images)
    [path] = list(tmp_path.glob("*/visual/*/*.safetensors"))
    path.write_bytes(b"garbage")
    cache = FeatureCache(model, tmp_path)
    with pytest.warns(UserWarning, match="unreadable"):
        feats = cache.visual(images)
    assert cache.stats["visual"].corrupt == 1
    assert torch.equal(feats.high, model.encode_visual(images).high)


def test_augmentation_mode_does_not_cache_images(tmp_path):
    model = tiny_model()
    images, texts = _batch(2)
    cache = FeatureCache(model, tmp_path, cache_visual=False)
    cache.visual(images), cache.text(texts)
    assert not list(tmp_path.glob("*/visual/*/*")) and list(tmp_path.glob("*/text/*/*"))


def test_lr_schedules():
    const = TrainConfig(warmup_steps=4)
    assert [const.lr_factor(s) for s in range(5)] == [0.25, 0.5, 0.75, 1.0, 1.0]
    cos = TrainConfig(lr_schedule="cosine", schedule_steps=100)
    assert cos.lr_factor(0) == 1.0 and cos.lr_factor(50) == pytest.approx(0.5) and cos.lr_factor(100) == 0.0
    assert cos.lr_factor(150) == 0.0  # a run extended past its schedule stays at the end of it


@pytest.mark.parametrize("options, message", [
    (dict(lr_schedule="cosine"), "schedule_steps"),
    (dict(lr_schedule="step"), "unknown lr_schedule"),
    (dict(model_options={"high_dim": 64}), "cannot be set by a run"),
    (dict(model_options={"target_weight": -1}), "must be a number >= 0"),
    (dict(model_options={"input_size": 320.0}), "input_size must be a positive integer"),
    (dict(model_options={"decoder_dims": 16}), "decoder_dims must be a list of positive integers"),
    (dict(model_options={"decoder_upsample": [1, 0]}), "decoder_upsample must be a list of positive integers"),
    (dict(model_options={"decoder_dims": [16]}, init="M"), "needs --reinit decoder"),
    (dict(warmup_steps=-3), "warmup_steps"),
])
def test_config_rejects_bad_schedules_and_model_options(options, message, tmp_path):
    with pytest.raises(GraspclipError, match=message):
        TrainConfig(data=None, out=str(tmp_path / "run"), **options).validate(need_data=False)
