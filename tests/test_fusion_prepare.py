"""The fusion's text-free parts, computed once per image (TaskOrientedFusion.prepare): the same
maps and grasps as computing them per instruction, and never another model's or stale weights'."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from graspclip.errors import GraspclipError
from graspclip.models import GraspCLIP
from helpers.train import INPUT, WORDS, tiny_model

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _inputs(model: GraspCLIP, batch: int = 2):
    torch.manual_seed(1)
    images = torch.rand(batch, 3, INPUT, INPUT)
    return model.encode_visual(images), model.encode_text(list(WORDS[:batch]))


def _image(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (48, 80, 3), dtype=np.uint8)


def _lively(model: GraspCLIP) -> GraspCLIP:
    """Open FAG's gates, so the prepared path is checked with the words reaching the map."""
    with torch.no_grad():
        for name, p in model.fusion.named_parameters():
            if name.endswith(("alpha_sa", "alpha_ca", "alpha_ffn")):
                p.fill_(0.5)
    return model.eval()


@pytest.mark.parametrize("options", [dict(fusion=("cog", "fag")), dict(fusion=("cog", "none")), dict(fusion=("fag",)),
                                     dict(fusion=("cog", "cog"), ground_skip=True), dict(mid_fag=True)])
def test_prepared_fusion_matches_the_plain_one(options):
    model = _lively(tiny_model(cls=GraspCLIP, **options))
    visual, text = _inputs(model)
    with torch.no_grad():
        parts = model.fusion.prepare(visual)
        plain, prepared = model.fusion(visual, text), model.fusion(visual, text, parts)
    assert ("coarse" in parts) == (not options.get("ground_skip", False))  # a gated skip depends on the words
    assert "fine" in parts and "v_high" in parts
    for key in plain:
        torch.testing.assert_close(prepared[key], plain[key], rtol=1e-5, atol=1e-5)
    assert plain["v_fag"].abs().max() > 1e-3  # not a map of zeros matching another


def test_a_gated_skip_refuses_a_skip_part():
    model = tiny_model(cls=GraspCLIP, ground_skip=True).eval()
    visual, text = _inputs(model)
    with torch.no_grad():
        fine_only = model.fusion.prepare(visual)
        part = model.fusion.fine.up.skip_part(visual.low)
        x = model.fusion.project_high(visual.high)
        with pytest.raises(GraspclipError, match="gates"):
            model.fusion.coarse(x, visual.mid, text, part)
    assert "coarse" not in fine_only


def _grasps(model, image, instruction="use the knife to cut"):
    return [(g.x, g.y, g.theta, g.width, g.score) for g in model.predict(image, instruction, top_k=3)]


def test_an_encoding_keeps_its_parts_for_the_next_instruction():
    model = _lively(tiny_model(cls=GraspCLIP))
    image = _image()
    encoding = model.encode_image(image)
    assert encoding.prepared is None
    first = _grasps(model, encoding, WORDS[0])
    kept = encoding.prepared
    assert kept is not None
    second = _grasps(model, encoding, WORDS[1])
    assert encoding.prepared is kept  # computed once, read again
    np.testing.assert_allclose(first, _grasps(model, image, WORDS[0]), atol=1e-4)
    np.testing.assert_allclose(second, _grasps(model, image, WORDS[1]), atol=1e-4)


def test_another_models_or_changed_weights_parts_are_not_reused():
    a = _lively(tiny_model(0, cls=GraspCLIP))
    b = copy.deepcopy(a)  # the same encoder's features, other fusion weights
    with torch.no_grad():
        for p in b.fusion.parameters():
            p.mul_(1.5)
    image = _image(2)
    encoding = a.encode_image(image)
    _grasps(a, encoding)
    np.testing.assert_allclose(_grasps(b, encoding), _grasps(b, image), atol=1e-4)  # b's own parts, not a's
    # New weights in a, loaded in place: its parts from before are stale.
    encoding = a.encode_image(image)
    _grasps(a, encoding)
    a.load_state_dict(b.state_dict())
    np.testing.assert_allclose(_grasps(a, encoding), _grasps(b, image), atol=1e-4)
