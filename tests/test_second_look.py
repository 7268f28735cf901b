"""The second look (graspclip.models.second_look, graspclip.train.second_look): crops, reranking, saving, fitting."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from graspclip.errors import GraspclipError
from graspclip.grasp import Grasp
from graspclip.inference import PAD_VALUE, crop_at
from graspclip.models import second_look as sl

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_a_crop_is_centred_on_its_point_and_grey_beyond_the_edge():
    rgb = np.arange(10 * 10 * 3, dtype=np.uint8).reshape(10, 10, 3)
    inside = crop_at(rgb, 5, 5, 4)
    assert np.array_equal(inside, rgb[3:7, 3:7])
    corner = crop_at(rgb, 0, 0, 4)
    assert np.array_equal(corner[2:, 2:], rgb[:2, :2])
    assert (corner[:2] == PAD_VALUE).all() and (corner[:, :2] == PAD_VALUE).all()
    assert (crop_at(rgb, 100, 100, 4) == PAD_VALUE).all()


def two_category_look(beta: float) -> sl.SecondLook:
    """Feature 0 says category a, feature 1 says b; every sentence asks for b."""
    look = sl.SecondLook(sl.SecondLookConfig(categories=["a", "b"], top_k=2, alpha=1.0, beta=beta), 2, 3)
    with torch.no_grad():
        look.classify.weight.copy_(torch.tensor([[8.0, 0.0], [0.0, 8.0]]))
        look.classify.bias.zero_()
        look.want.weight.zero_()
        look.want.bias.copy_(torch.tensor([-8.0, 8.0]))
    return look.eval()


class FakeModel:
    def encode_text(self, instructions, fast=False):
        from graspclip.models.features import TextFeatures

        n = len(instructions)
        return TextFeatures(torch.zeros(n, 3), torch.zeros(n, 1, 3), torch.ones(n, 1, dtype=torch.bool))


@pytest.fixture
def crops_by_x(monkeypatch):
    """A crop's features: category a left of x = 50, b right of it."""
    def features(model, rgb, points, side, size, batch=16):
        return torch.tensor([[1.0, 0.0] if x < 50 else [0.0, 1.0] for x, _ in points])

    monkeypatch.setattr(sl, "crop_features", features)


def test_the_candidate_on_the_wanted_category_moves_up_and_the_tail_stays(crops_by_x):
    grasps = [Grasp(10, 10, 0, 10, 5, score=0.6), Grasp(80, 10, 0, 10, 5, score=0.5),
              Grasp(90, 90, 0, 10, 5, score=0.4)]
    rgb = np.zeros((100, 100, 3), np.uint8)
    reranked = two_category_look(beta=1.0).rerank(FakeModel(), rgb, "the b", grasps)
    assert [g.x for g in reranked] == [80, 10, 90]  # the third is beyond top_k = 2: left where it was
    assert [g.x for g in two_category_look(beta=0.0).rerank(FakeModel(), rgb, "the b", grasps)] == [10, 80, 90]


def test_a_saved_second_look_loads_with_the_same_scores(tmp_path, crops_by_x):
    look = two_category_look(beta=0.7)
    look.save_pretrained(tmp_path)
    again = sl.SecondLook.from_pretrained(tmp_path)
    assert again.config == look.config
    feats, sentence = torch.rand(4, 2, 2), torch.rand(4, 3)
    assert torch.equal(look.match(feats, sentence), again.match(feats, sentence))


def test_a_missing_or_broken_second_look_is_named(tmp_path):
    with pytest.raises(GraspclipError, match="has no second look"):
        sl.SecondLook.from_pretrained(tmp_path)
    two_category_look(beta=1.0).save_pretrained(tmp_path)
    (tmp_path / sl.WEIGHTS_NAME).write_bytes(b"not safetensors")
    with pytest.raises(GraspclipError, match=sl.WEIGHTS_NAME):
        sl.SecondLook.from_pretrained(tmp_path)
    (tmp_path / sl.CONFIG_NAME).write_text("{")
    with pytest.raises(GraspclipError, match=sl.CONFIG_NAME):
        sl.SecondLook.from_pretrained(tmp_path)


def test_the_classifier_and_the_weights_learn_what_the_data_says():
    from graspclip.train.second_look import fit_classifier, fit_weights

    rng = np.random.default_rng(0)
    labels = torch.tensor(rng.integers(0, 2, 400))
    features = torch.tensor(rng.normal(size=(400, 2)), dtype=torch.float32) + 3 * torch.stack(
        [labels == 0, labels == 1], 1).float()
    look = sl.SecondLook(sl.SecondLookConfig(categories=["a", "b"], top_k=2), 2, 3)
    fit_classifier(look, features, labels)
    assert (look.category_log_probs(features).argmax(1) == labels).float().mean() > 0.95
    with torch.no_grad():
        look.want.weight.zero_()
        look.want.bias.copy_(torch.tensor([-8.0, 8.0]))  # every sentence asks for b
    # Lists of two where the model prefers the first, but only the one that looks like b passes.
    n = 200
    first_is_b = torch.tensor(rng.integers(0, 2, n)).bool()
    b, a = torch.tensor([0.0, 4.0]), torch.tensor([4.0, 0.0])
    feats = torch.stack([torch.where(first_is_b[:, None], b, a), torch.where(first_is_b[:, None], a, b)], 1)
    lists = {"features": feats, "sentence": torch.zeros(n, 3), "quality": torch.tensor([[0.6, 0.5]]).repeat(n, 1),
             "ok": torch.stack([first_is_b, ~first_is_b], 1)}
    fit_weights(look, lists)
    assert look.config.beta > 0.5
    with torch.no_grad():
        pick = look.scores(lists["quality"], look.match(feats, lists["sentence"])).argmax(1)
    assert lists["ok"][torch.arange(n), pick].all()


def test_fit_on_a_generated_dataset_then_evaluate_with_it(tmp_path):
    """The whole path on two tiny generated scenes and a tiny untrained model: fit, save, load, eval."""
    from graspclip.data.generate import GenerateConfig, generate_dataset
    from graspclip.evaluate import WithSecondLook, evaluate
    from graspclip.train.second_look import fit_second_look
    from helpers.train import tiny_model

    data = tmp_path / "data"
    generate_dataset(data, GenerateConfig(n_scenes=3, seed=1, image_size=64), progress=False)
    model = tiny_model().eval()
    look, report = fit_second_look(model, data, data, sl.SecondLookConfig(top_k=3), list_limit=12,
                                   log=lambda _: None)
    assert report["object_crops"] > 0 and report["lists"] > 0
    assert len(look.config.categories) == look.classify.out_features
    look.save_pretrained(tmp_path / "look")
    wrapped = WithSecondLook(model, sl.SecondLook.from_pretrained(tmp_path / "look"))
    plain = evaluate(model, data, side="train", max_samples=12)
    second = evaluate(wrapped, data, side="train", max_samples=12)
    assert second.n == plain.n == 12
    assert second.j_at_k.rate == plain.j_at_k.rate  # the same top-5, reordered within its first three


def test_second_look_command_names_a_missing_dataset_in_one_line(tmp_path, capsys):
    from graspclip.cli import main

    code = main(["second-look", "--model", str(tmp_path), "--objects-data", str(tmp_path / "nowhere"),
                 "--lists-data", str(tmp_path / "nowhere")])
    err = capsys.readouterr().err
    assert code == 1 and "nowhere" in err and err.count("\n") == 1


def test_the_robot_predictor_reranks_with_the_look_and_keeps_its_top_k(crops_by_x):
    from types import SimpleNamespace

    from graspclip.robot.predictors import ModelPredictor, load_predictor

    grasps = [Grasp(10, 10, 0, 10, 5, score=0.6), Grasp(80, 10, 0, 10, 5, score=0.5)]

    class Model(FakeModel):
        def encode_image(self, rgb):
            return rgb

        def predict(self, image, instruction, top_k=1, return_maps=False):
            return (grasps[:top_k], {}) if return_maps else grasps[:top_k]

    obs = SimpleNamespace(rgb=np.zeros((100, 100, 3), np.uint8), instruction="the b", top_k=1)
    assert [g.x for g in ModelPredictor(Model())(obs)] == [10]
    assert [g.x for g in ModelPredictor(Model(), look=two_category_look(beta=1.0))(obs)] == [80]
    with pytest.raises(GraspclipError, match="oracle"):
        load_predictor("oracle", second_look=True)
