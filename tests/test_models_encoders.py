"""Encoders: the EfficientNet-Lite0 port, feature shapes, freezing, instruction handling, registry."""

import warnings

import numpy as np
import pytest
import torch

from graspclip.errors import GraspclipError
from graspclip.models import create_encoder, list_encoders, register_encoder
from graspclip.models.efficientnet import lite0_classifier, load_lite0_state_dict

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest.py

ESPRESSO, CUP, COFFEE_MUG = 967, 968, 504  # ImageNet class indices
H, W = 224, 160  # a non-square input: strides must hold per axis


@pytest.fixture(scope="module")
def classifier():
    return lite0_classifier(pretrained=True)


@pytest.fixture(scope="module")
def clip():
    with pytest.warns(UserWarning, match="random weights"):
        return create_encoder("clip-rn50")


def _lite0_input(rgb: np.ndarray) -> torch.Tensor:
    from PIL import Image

    x = np.asarray(Image.fromarray(rgb).resize((224, 224), Image.BILINEAR), np.float32) / 255.0
    return (torch.from_numpy(x).permute(2, 0, 1)[None] - 0.5) / 0.5


# ---- the EfficientNet-Lite0 port --------------------------------------------------------------
def test_ported_classifier_recognises_a_real_photo(classifier):
    skimage_data = pytest.importorskip("skimage.data")
    with torch.no_grad():
        probs = classifier(_lite0_input(skimage_data.coffee())).softmax(-1)[0]
    top3 = probs.topk(3).indices.tolist()
    assert top3[0] == ESPRESSO and probs[ESPRESSO] > 0.8
    assert {CUP, COFFEE_MUG} <= set(top3)


def test_port_matches_the_reference_implementation(classifier):
    ref_module = pytest.importorskip("efficientnet_lite_pytorch")
    ref = ref_module.EfficientNet.from_name("efficientnet-lite0")
    ref.load_state_dict(load_lite0_state_dict())
    ref.eval()
    x = torch.randn(2, 3, 224, 224, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        assert torch.allclose(classifier(x), ref(x), atol=1e-4)


def test_backbone_uses_the_ported_weights(classifier, offline):
    backbone = offline.visual
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        y = classifier.bn1(classifier.conv_stem((x - 0.5) / 0.5))
        y = classifier.blocks(y)  # the trunk up to stride 32, before the classifier's head
        assert torch.allclose(backbone(x).high, y, atol=1e-5)


# ---- every encoder ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["offline", "clip-rn50", "random"])
def test_feature_shapes(name, offline, clip):
    enc = {"offline": offline, "clip-rn50": clip}.get(name) or create_encoder(name)
    low_c, mid_c, high_c = enc.channels
    v = enc.encode_visual(torch.rand(2, 3, H, W))
    assert v.low.shape == (2, low_c, H // 4, W // 4)
    assert v.mid.shape == (2, mid_c, H // 16, W // 16)
    assert v.high.shape == (2, high_c, H // 32, W // 32)
    t = enc.encode_text(["pick up the mug", "hand me the knife by its handle please"])
    assert t.sentence.shape == (2, enc.sentence_dim)
    assert t.tokens.shape[0] == 2 and t.tokens.shape[2] == enc.token_dim and t.tokens.shape[1] <= 77
    assert t.mask.dtype == torch.bool and t.mask.shape == t.tokens.shape[:2]
    assert t.mask[0].sum() < t.mask[1].sum()  # the shorter instruction has padding


def test_paper_encoder_sizes(clip):
    assert clip.channels == (256, 1024, 2048)
    assert (clip.sentence_dim, clip.token_dim) == (1024, 512)
    t = clip.encode_text(["pick up the knife"])
    assert t.tokens.shape == (1, 77, 512)
    assert t.mask[0].tolist() == [True] * 6 + [False] * 71  # SOT, 4 words, EOT


def test_offline_encoder_sizes_and_sentence_pooling(offline):
    assert offline.channels == (24, 112, 320)
    assert offline.sentence_dim == offline.token_dim == 384
    t = offline.encode_text(["pour water", "a cup", "scissors"])
    assert torch.allclose(t.sentence.norm(dim=-1), torch.ones(3), atol=1e-5)  # sentence-transformers normalises
    # Pretrained semantics (REFERENCES.md): "pour water" is nearer a cup than scissors.
    pour, cup, scissors = t.sentence
    assert pour @ cup > pour @ scissors


def test_encoders_are_frozen_and_stay_in_eval(offline):
    parent = torch.nn.ModuleDict({"encoder": offline, "head": torch.nn.Linear(2, 2)})
    parent.train()
    assert parent["head"].training and not offline.training
    assert not any(m.training for m in offline.modules())
    assert not any(p.requires_grad for p in offline.parameters())
    images = torch.rand(1, 3, 64, 64, requires_grad=True)
    v = offline.encode_visual(images)
    assert not v.high.requires_grad and not offline.encode_text(["a mug"]).tokens.requires_grad


def test_inference_form_gives_the_plain_features_and_keeps_the_state(offline):
    from graspclip.train.cache import weights_fingerprint

    state, fingerprint = offline.state_dict(), weights_fingerprint(offline)
    images = torch.rand(2, 3, 320, 320, generator=torch.Generator().manual_seed(0))
    plain = offline.encode_visual(images)
    fast = offline.encode_visual(images, fast=True)
    for name in ("low", "mid", "high"):
        a, b = getattr(plain, name), getattr(fast, name)
        assert b.is_contiguous()  # the ordinary layout, whatever the inference form computes in
        torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-4)
    form = offline._inference_visual()
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in form.modules())  # all folded
    assert any(isinstance(m, torch.nn.BatchNorm2d) for m in offline.visual.modules())  # the plain one untouched
    # Not a submodule: the saved state and the feature cache's key see only the plain backbone.
    assert offline.state_dict().keys() == state.keys() and weights_fingerprint(offline) == fingerprint
    assert offline._inference_visual() is form  # built once


def test_text_inference_form_gives_the_plain_features_for_any_batch_and_length(offline):
    from graspclip.models.encoders import FAST_TEXT_AFTER
    from graspclip.train.cache import weights_fingerprint

    state, fingerprint = offline.state_dict(), weights_fingerprint(offline)
    offline.__dict__.pop("_fast_text_calls", None)
    offline.__dict__.pop("_inference_text_form", None)
    batches = [["use the mug to pour water"],  # the trace's example lengths, then others, padded
               ["pick up the hammer", "use the knife to cut the apple into small pieces, carefully", "mug"]]
    for i, batch in enumerate(batches * FAST_TEXT_AFTER):
        plain, fast = offline.encode_text(batch), offline.encode_text(batch, fast=True)
        assert torch.equal(fast.mask, plain.mask)
        torch.testing.assert_close(fast.tokens[fast.mask], plain.tokens[plain.mask], rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(fast.sentence, plain.sentence, rtol=1e-5, atol=1e-5)
        built = "_inference_text_form" in offline.__dict__
        assert built == (i + 1 >= FAST_TEXT_AFTER)  # a one-shot prediction runs the plain encoder
    assert offline._inference_text().model is offline.text.model  # the same weights, traced beside them
    assert offline.state_dict().keys() == state.keys() and weights_fingerprint(offline) == fingerprint


def test_random_encoder_is_seeded_and_untrained(offline):
    a, b, c = create_encoder("random", seed=0), create_encoder("random", seed=0), create_encoder("random", seed=1)
    x = torch.rand(1, 3, 64, 64)
    assert torch.equal(a.encode_visual(x).high, b.encode_visual(x).high)
    assert not torch.equal(a.encode_visual(x).high, c.encode_visual(x).high)
    assert not torch.allclose(a.encode_visual(x).high, offline.encode_visual(x).high)
    assert torch.equal(a.encode_text(["a mug"]).tokens, b.encode_text(["a mug"]).tokens)


# ---- instructions -----------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [[""], ["   \n"], ["ok", ""], [], "a plain string", [3]])
def test_bad_instructions_are_refused(offline, bad):
    with pytest.raises(GraspclipError):
        offline.encode_text(bad)


@pytest.mark.parametrize("name", ["offline", "clip-rn50"])
def test_long_instruction_is_truncated_with_a_warning(name, offline, clip):
    enc = {"offline": offline, "clip-rn50": clip}[name]
    long = "pick up the red mug on the left side of the table " * 12
    with pytest.warns(UserWarning, match="only the first 77"):
        t = enc.encode_text([long])
    assert t.tokens.shape[1] == 77 and bool(t.mask.all())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        enc.encode_text(["pick up the red mug"])  # short: no warning


# ---- registry and CLIP weights ----------------------------------------------------------------
def test_registry():
    assert {"offline", "clip-rn50", "random"} <= set(list_encoders())
    with pytest.raises(GraspclipError, match="unknown encoder"):
        create_encoder("vit-huge")
    with pytest.raises(GraspclipError, match="does not accept"):
        create_encoder("random", colour="blue")
    with pytest.raises(ValueError):
        register_encoder("offline")(lambda: None)


@pytest.mark.slow  # builds CLIP RN50 twice, ~7 s
def test_clip_weights_from_a_local_safetensors_file(tmp_path):
    import open_clip
    from safetensors.torch import save_file

    torch.manual_seed(3)
    source = open_clip.create_model("RN50-quickgelu", pretrained=None).eval()
    path = tmp_path / "rn50.safetensors"
    save_file({k: v.contiguous() for k, v in source.state_dict().items()}, str(path))
    enc = create_encoder("clip-rn50", weights=str(path))
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        expected = source.visual.layer4(source.visual.layer3(source.visual.layer2(source.visual.layer1(
            source.visual.stem((x - enc.visual.mean) / enc.visual.std)))))
        assert torch.allclose(enc.encode_visual(x).high, expected, atol=1e-5)
        ids = open_clip.get_tokenizer("RN50")(["a mug"])
        assert torch.allclose(enc.encode_text(["a mug"]).sentence, source.encode_text(ids), atol=1e-5)


def test_clip_weights_errors(tmp_path):
    with pytest.raises(GraspclipError, match="not found"):
        create_encoder("clip-rn50", weights=str(tmp_path / "missing.safetensors"))
    pickled = tmp_path / "evil.pt"
    torch.save({"state_dict": {"x": torch.zeros(1)}, "obj": object()}, pickled)
    with pytest.raises(GraspclipError):
        create_encoder("clip-rn50", weights=str(pickled))
