"""Fusion, decoder, loss, config and save/load of the GraspCLIP network."""

import json

import numpy as np

import pytest
import torch

from graspclip.errors import GraspclipError
from graspclip.models import GraspCLIP, ModelConfig, PRESETS
from graspclip.models import graspclip as graspclip_module
from graspclip.models.fusion import AffordanceAttention

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest.py

SMALL = dict(input_size=64, map_size=32)  # the cpu architecture on a small input: fast tests
FUSIONS = [("cog", "fag"), ("cog", "cog"), ("fag",), ("fag", "cog")]
INSTRUCTIONS = ["pick up the red block", "hand me the blue one"]


@pytest.fixture(scope="module")
def features(offline):
    images = torch.rand(2, 3, 64, 64, generator=torch.Generator().manual_seed(0))
    return offline.encode_visual(images), offline.encode_text(INSTRUCTIONS)


def small_model(offline, **overrides) -> GraspCLIP:
    torch.manual_seed(0)
    return GraspCLIP(ModelConfig.from_preset("cpu", **{**SMALL, **overrides}), encoder=offline)


def empty_targets(batch: int, size: int) -> dict:
    """Grasp-free target maps (quality, 120-bin angle, width) for a batch of size x size maps."""
    return {"quality": torch.zeros(batch, 1, size, size), "angle": torch.zeros(batch, 120, size, size),
            "width": torch.zeros(batch, 1, size, size)}


# ---- shapes -----------------------------------------------------------------------------------
@pytest.mark.parametrize("fusion", FUSIONS)
def test_every_fusion_variant_gives_the_same_shapes(offline, features, fusion):
    model = small_model(offline, fusion=fusion)
    out = model.forward_features(*features)
    assert {k: tuple(v.shape) for k, v in out.items()} == {
        "quality": (2, 1, 32, 32), "angle": (2, 120, 32, 32), "width": (2, 1, 32, 32)}
    assert all(torch.isfinite(v).all() for v in out.values())


@pytest.mark.slow  # builds the paper preset with CLIP RN50, ~6 s
def test_paper_preset_with_clip_rn50_matches_the_papers_sizes():
    with pytest.warns(UserWarning, match="random weights"):
        model = GraspCLIP(ModelConfig.from_preset("paper", encoder="clip-rn50"))
    with torch.no_grad():
        visual = model.encode_visual(torch.rand(1, 3, 320, 320))
        text = model.encode_text(["use the knife to cut an apple"])
        stages = model.fusion(visual, text)
        v_pred = model.decoder.body(stages["v_fag"])
        out = model.decoder(stages["v_fag"])
    size = lambda t: tuple(t.shape[2:]) + (t.shape[1],)  # H x W x C, as the paper writes them
    assert size(stages["v_high"]) == (10, 10, 1024)
    assert size(visual.mid) == (20, 20, 1024)
    assert size(visual.low) == (80, 80, 256)
    assert size(stages["v_cog"]) == (40, 40, 256)
    assert size(stages["v_fag"]) == (160, 160, 64)
    assert size(v_pred) == (320, 320, 16)
    words = model.encoder.encode_text(["use the knife to cut an apple"])  # l_sen and l_word, zero-padded
    assert (words.sentence.shape[1], words.tokens.shape[1:]) == (1024, (77, 512))
    assert torch.allclose(words.tokens[:, :text.tokens.shape[1]], text.tokens)  # the model trims the padding
    assert out["angle"].shape == (1, 120, 320, 320) and out["quality"].shape == (1, 1, 320, 320)


# ---- FAG gating -------------------------------------------------------------------------------
def test_fag_gates_start_at_zero_and_the_block_is_the_identity(features):
    _, text = features
    fag = AffordanceAttention(channels=32, token_dim=384, num_heads=4, ffn_ratio=2)
    assert [a.item() for a in (fag.alpha_sa, fag.alpha_ca, fag.alpha_ffn)] == [0.0, 0.0, 0.0]
    x = torch.randn(2, 32, 5, 7)
    assert torch.equal(fag(x, text), x)
    with torch.no_grad():
        fag.alpha_ca.fill_(1.0)
    y = fag(x, text)
    assert not torch.allclose(y, x)  # once opened, the words change the map
    padded = type(text)(text.sentence, text.tokens.clone(), text.mask)
    padded.tokens[~text.mask] = 1e3  # padding must be invisible to the cross-attention
    assert torch.allclose(fag(x, padded), y, atol=1e-5)


def test_a_decayed_fag_block_predicts_as_its_constant_shift_and_a_live_one_does_not(features):
    """What torch's Adam with weight decay left of every trained FAG (docs/training.md, Study 22):
    weights of ~1e-31, gates of ~1e-5, output biases of ~1e-4. In eval mode it is x + a constant."""
    _, text = features
    torch.manual_seed(0)
    fag = AffordanceAttention(channels=32, token_dim=384, num_heads=4, ffn_ratio=2).eval()
    x = torch.randn(2, 32, 5, 7)
    with torch.no_grad():
        for alpha in (fag.alpha_sa, fag.alpha_ca, fag.alpha_ffn):
            alpha.fill_(0.5)  # open gates: only the weights are dead
    assert fag.gated_off_shift() is None  # a live block runs in full
    with torch.no_grad():
        for name, p in fag.named_parameters():
            if not name.startswith("alpha") and name not in ("self_attn.out.bias", "cross_attn.out.bias",
                                                            "ffn.2.bias"):
                p.mul_(1e-31)
    shift = fag.gated_off_shift()
    assert shift is not None and shift.shape == (32,)
    fast = fag(x, text)
    full = fag.train()(x, text)  # training never takes the short cut
    fag.eval()
    assert torch.allclose(fast, full, rtol=0, atol=1e-6) and not torch.equal(full, x)
    with torch.no_grad():
        fag.self_attn.q.weight[0, 0] = 1e-3  # a weight moves (an optimiser step): the short cut is re-decided
    assert fag.gated_off_shift() is None


# ---- gradients --------------------------------------------------------------------------------
def test_gradients_reach_the_trainable_parts_only(offline):
    model = small_model(offline).train()
    assert not offline.training  # the parent's train() does not unfreeze the encoder
    images = torch.rand(2, 3, 64, 64)
    out = model(images, INSTRUCTIONS)
    targets = {k: torch.rand_like(v).round() for k, v in out.items()}
    model.loss(out, targets)[0].backward()
    assert all(p.grad is None for p in model.encoder.parameters())
    trainable = dict(model.named_parameters())
    names = [n for n, p in trainable.items() if p.requires_grad]
    assert names and all(not n.startswith("encoder.") for n in names)
    assert len(names) == len(model.trainable_parameters())
    assert all(trainable[n].grad is not None for n in names)
    fag = model.fusion.fine.grounding
    # Gates get a gradient at once; the gated branches only after their gate moved from 0.
    assert all(float(a.grad.abs()) > 0 for a in (fag.alpha_sa, fag.alpha_ca, fag.alpha_ffn))
    assert float(fag.self_attn.q.weight.grad.abs().sum()) == 0.0
    assert float(model.fusion.coarse.grounding.proj.weight.grad.abs().sum()) > 0  # COG learns from step 1
    assert float(model.decoder.angle.weight.grad.abs().sum()) > 0


# ---- loss -------------------------------------------------------------------------------------
def test_loss_weights_and_angle_mask(offline, features):
    model = small_model(offline, beta=3.0, gamma=0.5)
    out = {k: v.detach() for k, v in model.forward_features(*features).items()}
    targets = {k: torch.zeros_like(v) for k, v in out.items()}
    targets["quality"][:, :, 10:14, 10:14] = 1.0
    targets["angle"][:, 7, 10:14, 10:14] = 1.0
    targets["width"][:, :, 10:14, 10:14] = 0.3
    total, parts = model.loss(out, targets)
    assert torch.isclose(total, 3.0 * parts["quality"] + 0.5 * parts["angle"] + parts["width"])
    # Angle logits away from the grasp pixels are never read at decoding, so they cost nothing.
    moved = dict(out, angle=out["angle"].clone())
    moved["angle"][:, :, :5, :5] += 10.0
    assert torch.equal(model.loss(moved, targets)[1]["angle"], parts["angle"])
    # ... while the right bin at a grasp pixel lowers it.
    better = dict(out, angle=out["angle"].clone())
    better["angle"][:, 7, 10:14, 10:14] += 5.0
    assert model.loss(better, targets)[1]["angle"] < parts["angle"]
    with pytest.raises(GraspclipError, match="shape"):
        model.loss(out, dict(targets, width=targets["width"][:, :, :8]))


def test_loss_without_grasps_is_finite(offline, features):
    model = small_model(offline)
    out = model.forward_features(*features)
    total, parts = model.loss(out, {k: torch.zeros_like(v) for k, v in out.items()})
    assert torch.isfinite(total) and parts["angle"] == 0 and parts["width"] == 0
    total.backward()  # every head stays in the graph (DDP needs all parameters used)
    assert model.decoder.angle.weight.grad is not None


def test_batch_mismatch_is_refused(offline, features):
    visual, text = features
    with pytest.raises(GraspclipError, match="2 images but 1 instructions"):
        small_model(offline).forward_features(visual, offline.encode_text(["one"]))


# ---- text cache -------------------------------------------------------------------------------
def test_text_features_are_cached_per_instruction(offline, monkeypatch):
    model = small_model(offline)
    calls = []
    original = offline.encode_text
    monkeypatch.setattr(offline, "encode_text",
                        lambda texts, fast=False: calls.append(list(texts)) or original(texts, fast=fast))
    a = model.encode_text(["a mug", "a knife", "a mug"])
    b = model.encode_text(["a knife"])
    assert calls == [["a mug", "a knife"]]
    assert torch.equal(a.sentence[1], b.sentence[0]) and torch.equal(a.sentence[0], a.sentence[2])
    monkeypatch.setattr(graspclip_module, "TEXT_CACHE_SIZE", 2)
    model.encode_text(["a spoon"])
    assert list(model._text_cache) == [(False, "a knife"), (False, "a spoon")]  # least recently used went first
    model.encode_text(["a spoon"], fast=True)  # prediction's form is cached apart from training's
    assert calls[-1] == ["a spoon"] and list(model._text_cache) == [(False, "a spoon"), (True, "a spoon")]


# ---- config -----------------------------------------------------------------------------------
def test_config_json_round_trip_and_presets():
    cfg = ModelConfig.from_preset("paper", encoder="clip-rn50", fusion=("fag",), encoder_options={"weights": "x"})
    again = ModelConfig.from_json(cfg.to_json())
    assert again == cfg and again.fusion == ("fag",) and again.preset == "paper"
    assert ModelConfig() == ModelConfig.from_preset("cpu")
    assert set(PRESETS) == {"paper", "cpu"}
    assert json.loads(cfg.to_json())["codec"]["num_bins"] == 120


@pytest.mark.parametrize("bad", [dict(map_size=100), dict(input_size=100, map_size=50), dict(fusion=("cog", "x")),
                                 dict(fusion=()), dict(num_heads=5), dict(beta=-1.0),
                                 dict(rank_weight=-0.1)])
def test_config_validation(bad):
    with pytest.raises(GraspclipError, match="config|fusion"):
        ModelConfig.from_preset("cpu", **bad)


def test_config_rejects_unknown_keys_and_bad_json():
    with pytest.raises(GraspclipError, match="unknown model config keys"):
        ModelConfig.from_dict({"colour": "red"})
    with pytest.raises(GraspclipError, match="JSON"):
        ModelConfig.from_json("{not json")
    with pytest.raises(GraspclipError, match="unknown preset"):
        ModelConfig.from_preset("gpu")


# ---- save / load ------------------------------------------------------------------------------
def test_save_and_load_round_trip(offline, features, tmp_path):
    from safetensors.torch import load_file

    model = small_model(offline, fusion=("fag", "cog"))
    with torch.no_grad():
        for p in model.trainable_parameters():
            p.add_(0.01 * torch.randn_like(p))  # gates away from 0: every weight matters
    model.save_pretrained(tmp_path / "m")
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == ["config.json", "model.safetensors"]
    stored = load_file(str(tmp_path / "m" / "model.safetensors"))
    assert stored and not any(k.startswith("encoder.") for k in stored)
    loaded = GraspCLIP.from_pretrained(tmp_path / "m", encoder=offline)
    assert loaded.config == model.config and not loaded.training
    with torch.no_grad():
        a, b = model.forward_features(*features), loaded.forward_features(*features)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_load_rebuilds_the_encoder_from_its_config(tmp_path):
    """The random-encoder ablation end to end: its seeded encoder comes back identical."""
    torch.manual_seed(0)
    model = GraspCLIP(ModelConfig.from_preset("cpu", encoder="random", encoder_options={"seed": 7}, **SMALL))
    model.save_pretrained(tmp_path)
    loaded = GraspCLIP.from_pretrained(tmp_path)  # no encoder given: rebuilt from the config
    model.eval()
    images = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        out = model(images, ["a mug"])
        assert out["angle"].shape == (1, 120, 32, 32)
        assert torch.equal(out["quality"], loaded(images, ["a mug"])["quality"])


def test_load_errors(offline, tmp_path, monkeypatch):
    monkeypatch.setattr(graspclip_module, "shipped_model_dir", lambda: tmp_path / "nothing")
    with pytest.raises(GraspclipError, match="no shipped model"):
        GraspCLIP.from_pretrained()
    with pytest.raises(GraspclipError, match="config.json is missing"):
        GraspCLIP.from_pretrained(tmp_path)
    small_model(offline).save_pretrained(tmp_path / "cog_fag")
    cfg = json.loads((tmp_path / "cog_fag" / "config.json").read_text())
    cfg["fusion"] = ["cog", "cog"]  # weights no longer fit the architecture
    (tmp_path / "cog_fag" / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(GraspclipError, match="does not fit"):
        GraspCLIP.from_pretrained(tmp_path / "cog_fag", encoder=offline)


# ---- language scale (the bug that made a trained model ignore the instruction) -----------------
def _gate(model, text):
    gate = model.fusion.coarse.grounding
    with torch.no_grad():
        return gate.proj(gate.norm(text.sentence))


def test_the_sentence_gate_starts_at_unit_scale_and_differs_between_instructions(offline, features):
    """MiniLM's sentence is L2-normalised: projected raw, COG multiplies v_high by ~0.04 and the
    network learns from the un-gated skip map instead. With text_norm (the presets) it starts
    near unit scale, and two instructions give clearly different gates."""
    text = features[1]
    normed, raw = _gate(small_model(offline), text), _gate(small_model(offline, text_norm=False), text)
    assert normed.abs().mean() > 0.3 > 0.1 > raw.abs().mean()
    assert (normed[0] - normed[1]).norm() / normed[0].norm() > 0.3


def test_configs_saved_before_text_norm_load_without_it(offline):
    old = ModelConfig.from_preset("cpu", **SMALL).to_dict()
    del old["text_norm"]
    cfg = ModelConfig.from_dict(old)
    assert cfg.text_norm is False and ModelConfig.from_preset("cpu").text_norm is True
    model = GraspCLIP(cfg, encoder=offline)
    assert isinstance(model.fusion.coarse.grounding.norm, torch.nn.Identity)


def test_loading_a_model_flushes_denormals(offline, tmp_path):
    small_model(offline).save_pretrained(tmp_path / "m")
    torch.set_flush_denormal(False)
    subnormal = torch.tensor([1e-39])
    assert subnormal.item() != 0.0
    GraspCLIP.from_pretrained(tmp_path / "m", encoder=offline)
    try:
        assert (subnormal * 1.0).item() == 0.0
    finally:
        torch.set_flush_denormal(False)  # leave the process as other tests expect


def test_flushed_denormals_restores_the_previous_state():
    from graspclip.models.runtime import denormals_flushed, flushed_denormals

    torch.set_flush_denormal(False)
    with flushed_denormals():
        assert denormals_flushed()
    assert not denormals_flushed()


@pytest.mark.parametrize("sigma", [0.0, 2.0])
def test_sparse_angle_path_gives_the_dense_loss(sigma):
    # Training runs the angle head at grasp pixels only, from sparse targets: the same loss and gradients.
    from graspclip.data.dataset import _batch_angle_index
    from graspclip.grasp import Grasp
    from graspclip.models import ModelConfig

    torch.manual_seed(0)
    model = GraspCLIP(ModelConfig.from_preset("cpu", encoder="random", angle_label_sigma=sigma)).train()
    rng = np.random.default_rng(0)
    grasps = [[Grasp(*rng.uniform([40, 40, -1.5, 10, 5], [180, 180, 1.5, 40, 9])) for _ in range(12)] for _ in range(2)]
    dense = model.encode_targets(grasps)
    rows = [torch.from_numpy(model.codec.encode(g, (224, 224), (112, 112), sparse_angle=True)["angle_index"])
            for g in grasps]
    sparse = {"quality": dense["quality"], "width": dense["width"], "angle_index": _batch_angle_index(rows, 112 * 112)}
    with torch.no_grad():
        visual = model.encode_visual(torch.rand(2, 3, 224, 224))
    text = model.encode_text(["use the knife to cut the apple", "hand me the mug"])
    loss_a, parts_a = model.loss(model.forward_features(visual, text), dense)
    out = model.forward_features(visual, text, grasp_pixels=dense["quality"][:, 0] > 0)
    assert "angle" not in out and out["angle_rows"].shape == (int((dense["quality"] > 0).sum()), 120)
    loss_b, parts_b = model.loss(out, sparse)
    assert torch.allclose(loss_a, loss_b, rtol=1e-5)
    ga = torch.autograd.grad(loss_a, model.decoder.angle.weight)[0]
    gb = torch.autograd.grad(loss_b, model.decoder.angle.weight)[0]
    assert torch.allclose(ga, gb, atol=1e-7)


def test_smooth_labels_forgive_a_neighbouring_bin():
    from graspclip.models.decoder import circular_label_kernel

    k = circular_label_kernel(120, 2.0)
    assert k[0, 0] == 1.0 and k[0, 1] == k[0, 119] > 0.8 and k[0, 60] < 1e-6
    assert circular_label_kernel(120, 0.0) is None


def test_target_head_is_trained_only_when_asked():
    from graspclip.models import ModelConfig

    plain = GraspCLIP(ModelConfig.from_preset("cpu", encoder="random"))
    assert plain.decoder.target is None
    with torch.no_grad():
        visual = plain.encode_visual(torch.rand(1, 3, 224, 224))
    text = plain.encode_text(["hand me the mug"])
    assert "target" not in plain.forward_features(visual, text)
    plain.set_training_options(target_weight=2.0)
    out = plain.forward_features(visual, text)
    assert out["target"].shape == (1, 1, 112, 112)
    targets = empty_targets(1, 112)
    with pytest.raises(GraspclipError, match="target masks"):
        plain.loss(out, targets)
    targets["target"] = torch.zeros(1, 1, 112, 112)
    total, parts = plain.loss(out, targets)
    assert "target" in parts and torch.isclose(total, 20 * parts["quality"] + parts["angle"] + parts["width"]
                                                + 2.0 * parts["target"])


def test_rank_loss_rewards_the_argmax_on_any_grasp_pixel():
    from graspclip.models.decoder import rank_loss

    target = torch.zeros(3, 1, 4, 4)
    target[0, 0, 0, 0] = target[0, 0, 3, 3] = 1.0  # two grasps (two forks)
    target[1, 0, 1, 1] = 0.5
    logits = torch.zeros(3, 1, 4, 4)  # the third image has no grasp: left out of the mean

    def with_peak(r, c, image=0):
        x = logits.clone()
        x[image, 0, r, c] = 10.0
        return rank_loss(x, target)

    assert with_peak(0, 0) < with_peak(2, 1)  # a peak on a grasp beats one on another object
    assert torch.isclose(with_peak(0, 0), with_peak(3, 3))  # either grasp pixel may take the mass
    flat = rank_loss(logits, target)  # uniform map: -log(2/16) and -log(1/16), averaged
    assert torch.isclose(flat, -(np.log(2 / 16) + np.log(1 / 16)) / 2 * torch.ones(()), atol=1e-6)
    assert with_peak(0, 0, image=2) == flat  # the grasp-less image does not count
    assert rank_loss(logits, torch.zeros_like(target)) == 0.0


def test_rank_weight_adds_the_rank_term_to_the_loss_only_when_asked(offline, features):
    model = GraspCLIP(ModelConfig.from_preset("cpu", encoder="random"))
    with torch.no_grad():
        visual = model.encode_visual(torch.rand(1, 3, 224, 224))
    out = model.forward_features(visual, model.encode_text(["hand me the mug"]))
    targets = empty_targets(1, 112)
    targets["quality"][0, 0, 50, 60] = 1.0
    total, parts = model.loss(out, targets)
    assert "rank" not in parts
    model.set_training_options(rank_weight=0.5)
    total2, parts2 = model.loss(out, targets)
    assert torch.isclose(total2, total + 0.5 * parts2["rank"]) and parts2["rank"] > 0


def test_decoding_preset_refreshes_only_decode_fields():
    from graspclip.maps import DECODE_FIELDS
    from graspclip.models import ModelConfig

    old_codec = dict(PRESETS["cpu"]["codec"], jaw_height=14.0, angle_sigma=0.0, max_width=99.0)
    model = GraspCLIP(ModelConfig.from_preset("cpu", encoder="random", codec=old_codec))
    model.set_training_options(decoding="preset")
    assert model.codec.max_width == 99.0  # what the maps were trained with stays
    assert all(getattr(model.codec, k) == PRESETS["cpu"]["codec"][k] for k in DECODE_FIELDS)
    assert model.config.codec["jaw_height"] == model.codec.jaw_height


def test_skip_gate_starts_as_the_identity_and_learns(offline, features):
    visual, text = features
    plain, gated = small_model(offline), small_model(offline, ground_skip=True)
    gated.load_state_dict(plain.state_dict(), strict=False)  # same weights but the fresh gate
    with torch.no_grad():
        a, b = plain.forward_features(visual, text), gated.forward_features(visual, text)
    assert all(torch.equal(a[k], b[k]) for k in a)
    out = gated.forward_features(visual, text)
    grad = torch.autograd.grad(out["quality"].sum(), gated.fusion.coarse.skip_gate.proj.weight)[0]
    assert grad.abs().sum() > 0


def test_mid_fag_starts_as_the_identity_and_learns(offline, features, tmp_path):
    visual, text = features
    plain, grounded = small_model(offline), small_model(offline)
    grounded.set_training_options(mid_fag=True)
    block = grounded.fusion.coarse.skip_grounding
    assert isinstance(block, AffordanceAttention)
    with torch.no_grad():
        a, b = plain.forward_features(visual, text), grounded.forward_features(visual, text)
    assert all(torch.equal(a[k], b[k]) for k in a)
    out = grounded.forward_features(visual, text)
    grad = torch.autograd.grad(out["quality"].sum(), block.alpha_ca)[0]
    assert grad.abs() > 0  # the gates learn first, as FAG's do
    with torch.no_grad():
        block.alpha_ca.fill_(0.5)
        after = grounded.forward_features(visual, text)["quality"]
    assert not torch.equal(after, a["quality"])
    grounded.save_pretrained(tmp_path / "m")
    loaded = GraspCLIP.from_pretrained(tmp_path / "m", encoder=offline)
    with torch.no_grad():
        assert torch.equal(loaded.forward_features(visual, text)["quality"], after)


def test_tuned_high_stage_starts_as_the_frozen_encoder_and_trains_alone(offline, features, tmp_path):
    visual, text = features
    plain, tuned = small_model(offline), small_model(offline)
    tuned.set_training_options(tune_high=True)
    with torch.no_grad():  # a copy of the encoder's own mid -> high stages: the same model at first
        assert torch.equal(tuned.high_stage(visual.mid), visual.high)
        a, b = plain.forward_features(visual, text), tuned.forward_features(visual, text)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert {id(p) for p in tuned.high_stage.parameters()} <= {id(p) for p in tuned.trainable_parameters()}
    tuned.train()
    bn = [m for m in tuned.high_stage.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    assert bn and not any(m.training for m in bn)  # statistics stay the ImageNet ones
    before = [m.running_mean.clone() for m in bn]
    out = tuned.forward_features(visual, text)
    out["quality"].sum().backward()
    assert all(torch.equal(m.running_mean, r) for m, r in zip(bn, before))
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in tuned.high_stage.parameters())
    assert all(p.grad is None for p in offline.parameters())  # the shared encoder stays frozen
    with torch.no_grad():
        for p in tuned.high_stage.parameters():
            p.add_(0.01)
    tuned.save_pretrained(tmp_path / "m")
    loaded = GraspCLIP.from_pretrained(tmp_path / "m", encoder=offline)
    assert loaded.config.tune_high
    with torch.no_grad():
        assert torch.equal(loaded.high_stage(visual.mid), tuned.eval().high_stage(visual.mid))
        assert not torch.equal(loaded.high_stage(visual.mid), visual.high)


TUNE_OPTIONS = [{"tune_high": True}, {"tune_high": True, "tune_mid": True}]


@pytest.mark.parametrize("options", TUNE_OPTIONS, ids=["high", "mid-and-high"])
def test_tuned_stages_run_once_per_image_in_predict(offline, options):
    from graspclip.models import ImageEncoding

    model = small_model(offline)
    model.set_training_options(**options)
    with torch.no_grad():
        for p in [p for m in (model.mid_stage, model.high_stage) if m is not None for p in m.parameters()]:
            p.add_(0.01)  # tuned away from the frozen stages, so running them twice or never would show
    model.eval()
    image = np.random.default_rng(1).integers(0, 255, (64, 64, 3), dtype=np.uint8)
    tensor, transform = model.preprocess(image)
    frozen = model.encode_visual(tensor[None])
    text = model.encode_text([INSTRUCTIONS[0]])
    with torch.no_grad():
        expected = torch.sigmoid(model.forward_features(frozen, text)["quality"][0, 0]).numpy()
    encoding = model.encode_image(image)
    assert encoding.high_tuned
    for source in (image, encoding, ImageEncoding(frozen, transform)):  # the evaluation passes frozen features
        _, maps = model.predict(source, INSTRUCTIONS[0], return_maps=True)
        np.testing.assert_allclose(maps["quality"], expected, rtol=1e-4, atol=1e-5)
    with pytest.raises(GraspclipError, match="tuned encoder stages"):
        small_model(offline).eval().predict(encoding, INSTRUCTIONS[0])


@pytest.mark.parametrize("fast", [False, True])
def test_encoder_stops_early_with_the_same_features(offline, fast):
    images = torch.rand(2, 3, 64, 64, generator=torch.Generator().manual_seed(3))
    full = offline.encode_visual(images, fast=fast)
    low, mid = offline.encode_until(images, "mid", fast=fast)
    assert torch.equal(low, full.low) and torch.equal(mid, full.mid)
    (only_low,) = offline.encode_until(images, "low", fast=fast)
    assert torch.equal(only_low, full.low)


def test_tuned_mid_stage_starts_as_the_frozen_encoder_and_feeds_the_tuned_high_one(offline, features, tmp_path):
    visual, text = features
    with pytest.raises(GraspclipError, match="tune_mid needs tune_high"):
        small_model(offline).set_training_options(tune_mid=True)
    plain, tuned = small_model(offline), small_model(offline)
    tuned.set_training_options(tune_high=True, tune_mid=True)
    with torch.no_grad():  # copies of the encoder's own low -> mid -> high stages: the same model at first
        assert torch.equal(tuned.mid_stage(visual.low), visual.mid)
        a, b = plain.forward_features(visual, text), tuned.forward_features(visual, text)
    assert all(torch.allclose(a[k], b[k], atol=1e-6) for k in a)
    assert {id(p) for p in tuned.mid_stage.parameters()} <= {id(p) for p in tuned.trainable_parameters()}
    tuned.train()
    tuned.forward_features(visual, text)["quality"].sum().backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in tuned.mid_stage.parameters())
    with torch.no_grad():
        for p in tuned.mid_stage.parameters():
            p.add_(0.01)
        changed = tuned.eval().forward_features(visual, text)["quality"]
    assert not torch.allclose(changed, b["quality"])  # the tuned mid level reaches the maps (via the high stages too)
    tuned.save_pretrained(tmp_path / "m")
    loaded = GraspCLIP.from_pretrained(tmp_path / "m", encoder=offline)
    assert loaded.config.tune_mid
    with torch.no_grad():
        assert torch.equal(loaded.forward_features(visual, text)["quality"], changed)


def with_head(offline, features, head: str, **options):
    """A small model with an auxiliary head added (``options``), its training outputs, and batch
    targets that lack the head's masks, which the loss refuses."""
    visual, text = features
    model = small_model(offline)
    model.set_training_options(**options)
    model.train()
    out = model.forward_features(visual, text)
    targets = empty_targets(2, 32)
    with pytest.raises(GraspclipError, match=f"{head} masks"):
        model.loss(out, targets)
    return model, out, targets


def training_only_and_saved(model, visual, text, tmp_path, head: str):
    """An auxiliary head: absent from the outputs in eval mode (predict and export never see it); the
    model saved and loaded again."""
    model.eval()
    assert head not in model.forward_features(visual, text)
    model.save_pretrained(tmp_path / "m")
    return GraspCLIP.from_pretrained(tmp_path / "m")


def test_object_head_is_a_training_signal_on_v_cog(offline, features, tmp_path):
    visual, text = features
    model, out, targets = with_head(offline, features, "object", object_weight=0.5)
    assert out["object"].shape == (2, 1, 8, 8)  # v_cog: stride 8 of the 64-px input
    targets["object"] = torch.ones(2, 1, 32, 32)
    total, parts = model.loss(out, targets)
    assert torch.isclose(total, 20 * parts["quality"] + parts["angle"] + parts["width"] + 0.5 * parts["object"])
    loaded = training_only_and_saved(model, visual, text, tmp_path, "object")
    assert loaded.config.object_weight == 0.5 and loaded.fusion.object_head is not None


def test_category_head_is_a_training_signal_on_v_high(offline, features, tmp_path):
    from graspclip.ontology import load_ontology

    visual, text = features
    model, out, targets = with_head(offline, features, "category", category_weight=0.5)
    classes = len(load_ontology().categories)
    assert out["category"].shape == (2, classes, 2, 2)  # v_high: stride 32 of the 64-px input
    targets["category"] = torch.full((2, 32, 32), -1, dtype=torch.long)
    total, parts = model.loss(out, targets)
    assert float(parts["category"]) == 0.0  # no object anywhere: nothing to classify
    targets["category"][:, :16, :16] = 3  # one object in each image's first cell
    total, parts = model.loss(out, targets)
    expected = -torch.log_softmax(out["category"][:, :, 0, 0], dim=1)[:, 3].mean()
    assert torch.isclose(parts["category"], expected, atol=1e-6)
    assert torch.isclose(total, 20 * parts["quality"] + parts["angle"] + parts["width"] + 0.5 * parts["category"])
    assert torch.isclose(parts["category"], torch.log(torch.tensor(float(classes))))  # zero-initialised: uniform
    total.backward()
    assert model.fusion.category_head.weight.grad.abs().sum() > 0
    with torch.no_grad():
        model.fusion.category_head.weight.normal_()
    model.zero_grad()
    model.loss(model.forward_features(visual, text), targets)[0].backward()
    assert model.fusion.project_high[0].weight.grad.abs().sum() > 0  # once it knows something, it teaches v_high
    loaded = training_only_and_saved(model, visual, text, tmp_path, "category")
    assert loaded.config.category_weight == 0.5 and loaded.fusion.category_head is not None


def test_category_head_may_read_v_cog_and_stays_where_it_was_trained(offline, features, tmp_path):
    visual, text = features
    model = small_model(offline)
    model.set_training_options(category_weight=0.5, category_level="cog")
    model.train()
    out = model.forward_features(visual, text)
    assert out["category"].shape[-2:] == (8, 8)  # v_cog: stride 8 of the 64-px input
    model.save_pretrained(tmp_path / "m")
    loaded = GraspCLIP.from_pretrained(tmp_path / "m")
    assert loaded.config.category_level == "cog"
    with pytest.raises(GraspclipError, match="cannot move"):
        loaded.set_training_options(category_level="high")


def test_category_head_on_the_mid_level_teaches_the_tuned_mid_stages(offline, features, tmp_path):
    from graspclip.models.decoder import category_loss

    visual, text = features
    model = small_model(offline)
    model.set_training_options(category_weight=0.5, category_level="mid", tune_high=True, tune_mid=True)
    model.train()
    with torch.no_grad():  # past zero-init, so the head passes gradient on
        model.fusion.category_head.weight.normal_()
    out = model.forward_features(visual, text)
    assert out["category"].shape[-2:] == (4, 4)  # the /16 level of the 64-px input
    category_loss(out["category"], torch.full((2, 32, 32), 2, dtype=torch.long)).backward()
    assert model.mid_stage is not None
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.mid_stage.parameters())
    assert model.fusion.project_high[0].weight.grad is None  # it reads the /16 level, before v_high
    model.save_pretrained(tmp_path / "m")
    assert GraspCLIP.from_pretrained(tmp_path / "m").config.category_level == "mid"


def test_resized_model_predicts_grasps_of_the_same_size_in_original_pixels(offline, tmp_path):
    from graspclip.maps import INPUT_PIXEL_FIELDS

    model = small_model(offline)  # 64-px input, 32-px maps
    with torch.no_grad():  # a constant width map: the decoded width is then max_width / 2 exactly
        model.decoder.width.weight.zero_()
        model.decoder.width.bias.zero_()
    before = dict(model.config.codec)
    image = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    [small] = model.predict(image, INSTRUCTIONS[0])
    model.set_training_options(input_size=96, beta=5.0)
    assert (model.config.input_size, model.config.map_size, model.config.beta) == (96, 48, 5.0)
    for name, value in before.items():  # input-pixel lengths scale by 96 / 64; map-pixel and angle fields stay
        assert model.config.codec[name] == pytest.approx(value * 1.5 if name in INPUT_PIXEL_FIELDS else value)
    grasps, maps = model.predict(image, INSTRUCTIONS[0], return_maps=True)
    assert maps["quality"].shape == (48, 48)
    [large] = grasps
    assert (large.width, large.height) == pytest.approx((small.width, small.height))
    assert small.height == pytest.approx(320 / 64 * before["jaw_height"])  # the original image's pixels
    loaded = GraspCLIP.from_pretrained(model.save_pretrained(tmp_path / "m"))
    assert loaded.config == model.config
    with pytest.raises(GraspclipError, match="multiple of 32"):
        model.set_training_options(input_size=100)


def test_resizing_the_cpu_preset_to_320_gives_the_datasets_pixel_lengths():
    from graspclip.maps import GraspMapCodec

    config = ModelConfig.from_preset("cpu", encoder="random").resized(320)
    assert (config.input_size, config.map_size) == (320, 160)
    codec, full = config.codec_obj, GraspMapCodec()  # the codec's defaults are the 320-px scenes' lengths
    assert (codec.max_width, codec.jaw_height, codec.peak_min_distance) == pytest.approx(
        (full.max_width, full.jaw_height, full.peak_min_distance))
    assert (codec.quality_sigma, codec.width_sigma) == (PRESETS["cpu"]["codec"]["quality_sigma"],
                                                         PRESETS["cpu"]["codec"]["width_sigma"])


def test_tuned_stages_inference_form_matches_and_follows_the_weights(offline, features):
    visual, _ = features
    model = small_model(offline)
    model.set_training_options(tune_high=True, tune_mid=True)
    model.eval()
    with torch.no_grad():
        for stage, x in ((model.mid_stage, visual.low), (model.high_stage, visual.mid)):
            torch.testing.assert_close(stage(x, fast=True), stage(x), rtol=1e-3, atol=1e-4)
            for p in stage.parameters():
                p.add_(0.01)  # as an optimiser step would: the folded copy must not go stale
            torch.testing.assert_close(stage(x, fast=True), stage(x), rtol=1e-3, atol=1e-4)
    assert not any(k.startswith(("mid_stage._inference", "high_stage._inference")) for k in model.state_dict())


def test_a_prediction_without_maps_skips_the_target_head():
    from graspclip.models.decoder import TARGET_HEAD, GraspDecoder

    decoder = GraspDecoder(8, (8,), (1,), 120, target_head=True).eval()
    v_fag = torch.rand(1, 8, 16, 16)
    pixels = torch.zeros(1, 16, 16, dtype=torch.bool)
    pixels[0, 3, 4] = True
    with torch.no_grad():
        assert TARGET_HEAD not in decoder(v_fag, angle_map=False)  # predict without maps never reads it
        assert TARGET_HEAD in decoder(v_fag)  # return_maps shows it
        assert TARGET_HEAD in decoder(v_fag, pixels)  # training's loss reads it
