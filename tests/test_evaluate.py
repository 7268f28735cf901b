"""evaluate(): the metric pipeline (frames, top-1 vs J@k, breakdowns), the test-side guard, the CLI."""

from __future__ import annotations

import json
import math

import pytest
import torch
from torch import nn

from graspclip.errors import GraspclipError
from graspclip.evaluate import evaluate, evenly_spaced
from graspclip.grasp import Grasp
from graspclip.train.cache import FeatureCache
from helpers.train import INPUT, FakeGraspDataset, single_thread, tiny_model


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield


class Oracle(nn.Module):
    """Predicts, for the samples in loader order, grasps derived from the dataset's ground truth."""

    def __init__(self, dataset: FakeGraspDataset, order, ranked):
        super().__init__()
        self.config = tiny_model().config
        self.dataset, self.order, self.ranked = dataset, iter(order), ranked
        self.anchor = nn.Parameter(torch.zeros(1))

    def encode_visual(self, images):
        from graspclip.models.features import VisualFeatures

        return VisualFeatures(images, images, images)

    def predict_batch(self, encodings, instructions, top_k=1):
        assert all(e.transform.scale == 1.0 for e in encodings)  # the input frame is the dataset's frame
        return [self.ranked(self.dataset.grasp(next(self.order)))[:top_k] for _ in instructions]


def turned(g: Grasp) -> Grasp:
    return Grasp(g.x, g.y, g.theta + math.pi / 2, g.width, g.height)


@pytest.mark.parametrize("ranked, top1, any_k", [
    (lambda g: [g], 1.0, 1.0),
    (lambda g: [turned(g)], 0.0, 0.0),  # right place, wrong angle
    (lambda g: [turned(g), g.translated(3, 0)], 0.0, 1.0),  # right only at rank 2: J@k, not top-1
    (lambda g: [], 0.0, 0.0),  # no prediction is a failure, not a skipped sample
])
def test_success_and_j_at_k_follow_the_metric(ranked, top1, any_k):
    data = FakeGraspDataset(6, side="test", with_maps=False)
    report = evaluate(Oracle(data, range(6), ranked), data, top_k=2)
    assert report.n == 6 and report.side == "test"
    assert report.success.rate == top1 and report.j_at_k.rate == any_k
    assert sum(r.n for r in report.breakdown["kind"].values()) == 6
    assert sum(r.n for r in report.breakdown["category"].values()) == 3  # object instructions only


def test_max_samples_takes_evenly_spaced_samples():
    assert evenly_spaced(10, 3) == [0, 4, 9] and evenly_spaced(3, None) == [0, 1, 2]
    data = FakeGraspDataset(10, side="test", with_maps=False)
    report = evaluate(Oracle(data, [0, 4, 9], lambda g: [g]), data, max_samples=3)
    assert report.n == 3 and report.success.rate == 1.0 and sorted(data.reads) == [0, 4, 9]


def test_training_samples_are_read_only_when_asked_for():
    train_side = FakeGraspDataset(4, side="train", with_maps=False)
    with pytest.raises(GraspclipError, match="side 'train'"):
        evaluate(Oracle(train_side, range(4), lambda g: [g]), train_side)
    report = evaluate(Oracle(train_side, range(4), lambda g: [g]), train_side, side="train")
    assert report.side == "train" and "TRAINING samples" in report.format()
    with pytest.raises(GraspclipError, match="unknown side"):
        evaluate(Oracle(train_side, range(4), lambda g: [g]), train_side, side="val")


def test_real_model_with_cached_features_gives_the_same_report(tmp_path):
    model = tiny_model()
    data = FakeGraspDataset(5, side="test", with_maps=False)
    plain = evaluate(model, data, top_k=3)
    cache = FeatureCache(model, tmp_path)
    cached = evaluate(model, data, top_k=3, features=cache)
    again = evaluate(model, data, top_k=3, features=cache)
    assert plain.to_dict() == cached.to_dict() == again.to_dict()
    assert cache.stats["visual"].hits == 5 and model.training  # restored to the mode it had
    text = json.dumps(plain.to_dict())  # valid JSON (no NaN), numbers included
    assert '"n": 5' in text and plain.top_k == 3


def test_wrongly_sized_images_are_refused():
    data = FakeGraspDataset(2, side="test", with_maps=False)
    model = tiny_model(input_size=2 * INPUT, map_size=INPUT)
    with pytest.raises(GraspclipError, match="image_size=model.config.input_size"):
        evaluate(model, data)
