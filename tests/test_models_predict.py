"""Images in, grasps out: preprocessing, letterbox inverse, predict / encode_image / predict_batch,
and an overfitting run that must learn language-conditioned grasps on synthetic scenes."""

import math
import warnings

import numpy as np
import pytest
import torch
from PIL import Image

from graspclip.errors import GraspclipError
from graspclip.grasp import Grasp, angle_difference
from graspclip.metrics import grasp_success
from graspclip.models import GraspCLIP, ImageEncoding, ModelConfig
from graspclip.images import MAX_IMAGE_SIDE
from graspclip.inference import PAD_VALUE, letterbox, to_rgb_uint8
from helpers.models import block_scene, offline_encoder, one_thread

LOGIT = 10.0  # |logit| of a synthetic "certain" map value


@pytest.fixture(autouse=True, scope="module")
def _single_threaded():
    with one_thread():  # see one_thread: shared cores make two torch threads much slower
        yield


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return GraspCLIP(ModelConfig.from_preset("cpu"), encoder=offline_encoder()).eval()


def photo(h: int, w: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def same_grasps(a, b) -> bool:
    return len(a) == len(b) and all(np.allclose(g.to_array(), h.to_array(), atol=1e-3)
                                    and abs(g.score - h.score) < 1e-5 for g, h in zip(a, b))


def synthetic_outputs(model: GraspCLIP, grasps_per_image):
    """Logits that are confident exactly where the codec puts these grasps' targets."""
    t = model.encode_targets(grasps_per_image)
    width = t["width"].clamp(1e-4, 1 - 1e-4)
    return {"quality": (2 * t["quality"] - 1) * LOGIT, "angle": (2 * t["angle"] - 1) * LOGIT,
            "width": torch.log(width / (1 - width))}


# ---- conversion and letterbox -----------------------------------------------------------------
def test_letterbox_keeps_aspect_and_pads_with_grey():
    canvas, tf = letterbox(photo(100, 200), 224)
    assert canvas.shape == (224, 224, 3) and tf.scale == pytest.approx(224 / 200)
    assert tf.offset == (0, 56) and tf.region == (0, 56, 224, 112)
    assert (canvas[:56] == PAD_VALUE).all() and (canvas[168:] == PAD_VALUE).all()
    valid = tf.valid_mask(112)
    assert valid[28:84].all() and not valid[:28].any() and not valid[84:].any()
    g = Grasp(150.0, 40.0, 0.3, 30.0, 10.0)
    back = tf.to_original(tf.to_input(g))
    assert np.allclose(back.to_array(), g.to_array())


def test_preprocess_gives_a_unit_range_tensor(model):
    tensor, tf = model.preprocess(photo(120, 90))
    assert tensor.shape == (3, 224, 224) and tensor.dtype == torch.float32
    assert 0.0 <= float(tensor.min()) and float(tensor.max()) <= 1.0
    assert tf.original_size == (120, 90)


def test_image_conversions():
    rgb = photo(6, 5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # lossless conversions are silent
        assert np.array_equal(to_rgb_uint8(rgb[:, :, 0]), np.repeat(rgb[:, :, :1], 3, axis=2))  # grey
        assert np.array_equal(to_rgb_uint8(rgb[:, :, :1]), np.repeat(rgb[:, :, :1], 3, axis=2))
        opaque = np.concatenate([rgb, np.full((6, 5, 1), 255, np.uint8)], axis=2)
        assert np.array_equal(to_rgb_uint8(opaque), rgb)
        assert np.array_equal(to_rgb_uint8(Image.fromarray(rgb)), rgb)
        assert np.array_equal(to_rgb_uint8(rgb / 255.0), rgb)  # float in [0, 1]
        assert to_rgb_uint8(Image.fromarray(rgb).convert("P")).shape == (6, 5, 3)  # palette
    transparent = np.concatenate([rgb, np.zeros((6, 5, 1), np.uint8)], axis=2)
    with pytest.warns(UserWarning, match="alpha"):
        assert np.array_equal(to_rgb_uint8(transparent), rgb)
    deep = rgb.astype(np.uint16) * 257
    with pytest.warns(UserWarning, match="8 bits"):
        assert np.array_equal(to_rgb_uint8(deep), rgb)
    with pytest.warns(UserWarning, match="8 bits"):
        grey16 = to_rgb_uint8(Image.fromarray(deep[:, :, 0]).convert("I;16"))
    assert np.array_equal(grey16[:, :, 0], rgb[:, :, 0])


@pytest.mark.parametrize("bad, match", [
    (np.zeros((0, 10, 3), np.uint8), "empty"),
    (np.zeros((10, 0), np.uint8), "empty"),
    (np.zeros((MAX_IMAGE_SIDE + 1, 2, 3), np.uint8), "too large"),
    (np.zeros((4, 4, 5), np.uint8), "shape"),
    (np.zeros((2, 2, 2, 3), np.uint8), "shape"),
    (np.full((4, 4, 3), np.nan), "NaN"),
    (np.full((4, 4, 3), -3.0), "float image"),
    (np.full((4, 4), 70000, np.int32), "integer image"),
    ("photo.png", "not a path"),
    ([[1, 2], [3, 4]], "numpy array or a PIL image"),
])
def test_bad_images_are_refused(bad, match, model):
    with pytest.raises(GraspclipError, match=match):
        model.predict(bad, "pick up the mug")


def test_bad_instructions_and_arguments(model):
    with pytest.raises(GraspclipError, match="empty"):
        model.predict(photo(50, 60), "  ")
    with pytest.raises(GraspclipError, match="top_k"):
        model.predict(photo(50, 60), "a mug", top_k=0)
    with pytest.raises(GraspclipError, match="2 images but 1"):
        model.predict_batch([photo(50, 60), photo(50, 60)], ["a mug"])


# ---- predict: coordinates ---------------------------------------------------------------------
def test_predict_returns_grasps_in_original_pixels(model, monkeypatch):
    image = photo(300, 500)  # wide: letterboxed with bands above and below
    truth = Grasp(380.0, 90.0, math.radians(35), 80.0, 30.0)
    tf = model.encode_image(image).transform
    fake = synthetic_outputs(model, [[tf.to_input(truth)]])
    monkeypatch.setattr(model, "forward_features", lambda visual, text, **_: fake)
    [best] = model.predict(image, "pick up the mug")
    map_px = model.config.input_size / model.config.map_size / tf.scale  # one map pixel, original pixels
    assert abs(best.x - truth.x) <= map_px and abs(best.y - truth.y) <= map_px
    assert angle_difference(best.theta, truth.theta) <= model.codec.bin_size
    assert best.width == pytest.approx(truth.width, rel=0.05)
    assert best.height == pytest.approx(model.codec.jaw_height / tf.scale)
    assert best.score is not None and best.score > 0.5


def test_grasps_never_land_on_the_padding(model, monkeypatch):
    image = photo(100, 400)  # a thin strip: most of the input is padding
    tf = model.encode_image(image).transform
    in_image = Grasp(200.0, 50.0, 0.0, 40.0, 20.0)
    fake = synthetic_outputs(model, [[tf.to_input(in_image)]])
    fake["quality"] = fake["quality"].clone()
    fake["quality"][:, :, :12, :] = 2 * LOGIT  # a stronger peak on the top band of padding
    monkeypatch.setattr(model, "forward_features", lambda visual, text, **_: fake)
    grasps = model.predict(image, "pick up the mug", top_k=3)
    assert all(0 <= g.y <= 100 and 0 <= g.x <= 400 for g in grasps)
    assert grasps[0].iou(in_image) > 0.5


def test_top_k_maps_encoding_and_batch_agree(model):
    image, other = photo(200, 150, seed=1), photo(90, 160, seed=2)
    grasps, maps = model.predict(image, "pick up the mug", top_k=3, return_maps=True)
    assert 1 <= len(grasps) <= 3
    assert [g.score for g in grasps] == sorted((g.score for g in grasps), reverse=True)
    assert maps["quality"].shape == (112, 112) and maps["angle"].shape == (120, 112, 112)
    assert maps["width"].shape == (112, 112) and maps["valid"].dtype == bool
    assert float(maps["quality"][~maps["valid"]].max(initial=0.0)) == 0.0
    enc = model.encode_image(image)
    assert isinstance(enc, ImageEncoding)
    assert model.predict(enc, "pick up the mug", top_k=3) == grasps
    batch = model.predict_batch([image, enc, other], ["pick up the mug", "pick up the mug", "a knife"], top_k=3)
    # Batched convolutions round differently from single ones (~1e-7), hence approximate.
    assert same_grasps(batch[0], grasps) and same_grasps(batch[1], grasps)
    assert same_grasps(batch[2], model.predict(other, "a knife", top_k=3))


def test_the_angle_head_at_the_peaks_gives_the_full_maps_grasps(model):
    for seed, text in ((4, "pick up the mug"), (5, "use the knife to cut the apple"), (6, "hand me a spoon")):
        image = photo(240, 320, seed=seed)
        with_maps, _ = model.predict(image, text, top_k=5, return_maps=True)
        assert model.predict(image, text, top_k=5) == with_maps


def test_predict_path_gives_the_plain_maps(model):
    """encode_image / predict run the encoder's inference form (BatchNorm folded, channels-last);
    its maps must be the plain network's within float rounding."""
    tensor, _ = model.preprocess(photo(200, 150, seed=3))
    text = model.encode_text(["pick up the mug"])
    with torch.inference_mode():
        plain = model.forward_features(model.encode_visual(tensor[None]), text)
        fast = model.forward_features(model.encode_image(photo(200, 150, seed=3)).visual, text)
    for head in ("quality", "angle", "width"):
        assert (fast[head] - plain[head]).abs().max() < 1e-4


# ---- learning ---------------------------------------------------------------------------------
OVERFIT_SIZE = 128  # the cpu architecture on a smaller input keeps this test within seconds
OVERFIT_LR = 3e-3
OVERFIT_MAX_STEPS = 300
EVAL_EVERY = 10
TARGET_SUCCESS = 0.9


@pytest.mark.slow
def test_overfits_language_conditioned_grasps():
    """Four images, two coloured blocks each, one instruction per block: the model must grasp the
    block the instruction names (so it must use the language, not just the image)."""
    torch.manual_seed(0)
    cfg = ModelConfig.from_preset("cpu", input_size=OVERFIT_SIZE, map_size=OVERFIT_SIZE // 2)
    model = GraspCLIP(cfg, encoder=offline_encoder())
    rng = np.random.default_rng(0)
    samples = []
    for pair in [("red", "blue"), ("green", "yellow"), ("blue", "yellow"), ("red", "green")]:
        image, grasps = block_scene(rng, pair, OVERFIT_SIZE, jaw=model.codec.jaw_height)
        samples += [(image, f"pick up the {name} block", grasps[name]) for name in pair]
    # The encoders are frozen: encode once, train fusion + decoder on the cached features.
    visual = model.encode_visual(torch.stack([model.preprocess(s[0])[0] for s in samples]))
    text = model.encode_text([s[1] for s in samples])
    targets = model.encode_targets([s[2] for s in samples])  # square images: input px == image px
    optimiser = torch.optim.Adam(model.trainable_parameters(), lr=OVERFIT_LR)

    def success() -> float:
        model.eval()
        rate = np.mean([grasp_success(model.predict(img, instr)[0], gts) for img, instr, gts in samples])
        model.train()
        return rate

    assert success() < 0.5  # untrained: the test can fail
    history = []
    for step in range(1, OVERFIT_MAX_STEPS + 1):
        loss, _ = model.loss(model.forward_features(visual, text), targets)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if step % EVAL_EVERY == 0:
            history.append(success())
            if history[-1] >= TARGET_SUCCESS:
                break
    assert history[-1] >= TARGET_SUCCESS, f"success every {EVAL_EVERY} steps: {history}"
