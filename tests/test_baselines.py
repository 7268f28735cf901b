"""The baselines on tiny models: TAG's seeded, task-blind choice and its target, OG+TAG's box choice,
Grad-CAM maps, the image-text head, CLIPort-S's shapes and gradients."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from graspclip.baselines import (CLIPortS, ClipSimilarity, ContrastiveHead, CropScorer, GradCamTAG, OGTAG,
                                 RandomChoice, grad_cam, instance_boxes, task_agnostic)
from graspclip.baselines.head_training import train_head
from graspclip.baselines.og_tag import best_box
from graspclip.baselines.tag import TAG_FUSION, TaskAgnosticReader, scene_grasps
from graspclip.data.dataset import GraspDataset, collate_grasp_batch
from graspclip.evaluate import evaluate, predict_grasps, predict_samples
from graspclip.models import GraspCLIP
from graspclip.models.encoders import FrozenEncoder
from graspclip.models.features import TextFeatures
from test_data_helpers import reference_dataset
from helpers.train import INPUT, WORDS, FakeGraspDataset, TinyText, TinyVisual, single_thread, tiny_config

HIGH_CHANNELS = TinyVisual.channels[2]
CROP = 32  # the tiny encoder's smallest input (its /32 map is 1 x 1)
REF_MAP = 32  # target maps for the 64-px reference dataset


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield



def tiny(cls=GraspCLIP, seed: int = 0, **overrides) -> GraspCLIP:
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        return cls(tiny_config(**overrides), encoder=FrozenEncoder(TinyVisual(), TinyText())).eval()


def images(n: int = 2) -> torch.Tensor:
    data = FakeGraspDataset(n, side="test", with_maps=False)
    return torch.stack([data[i]["image"] for i in range(n)])


# ---- TAG ------------------------------------------------------------------------------------
def test_tag_choice_is_seeded_and_blind_to_the_instruction():
    tag = tiny(fusion=TAG_FUSION)
    image = images(1)
    key = lambda g: (g.x, g.y, g.theta)  # noqa: E731
    candidates = {key(g) for g in predict_grasps(tag, image, ["grasp an object"], top_k=10)[0]}
    assert len(candidates) > 1

    def choice(seed: int, words: str):
        batch = {"image": image, "instruction": [words]}
        return key(predict_samples(RandomChoice(tag, seed=seed), batch, 1)[0][0])

    for seed in range(3):
        assert len({choice(seed, w) for w in WORDS}) == 1  # the same image: the same pick, whatever the words
    picks = {choice(seed, WORDS[0]) for seed in range(12)}
    assert len(picks) > 1 and picks <= candidates  # other seeds pick other candidates, always TAG's own


def test_task_agnostic_target_is_every_grasp_of_the_scene(tmp_path_factory):
    root = reference_dataset(tmp_path_factory)
    plain = GraspDataset(root, "scene", "train")
    wrapped = task_agnostic(GraspDataset(root, "scene", "train", map_size=REF_MAP))
    for i in (0, len(plain) - 1):
        union = scene_grasps(plain.reader.annotations[plain.items[i]["scene"]])
        item = wrapped[i]
        assert item["instruction"] == plain[i]["instruction"]  # only the target changes
        assert len(union) >= len(plain[i]["grasps"])
        assert np.allclose(item["grasps"].numpy(), np.array([g.to_array() for g in union]), atol=1e-4)
        assert float(item["maps"]["quality"].sum()) > 0
    task_agnostic(wrapped)
    assert not isinstance(wrapped.reader._reader, TaskAgnosticReader)  # wrapping twice does not nest


# ---- OG+TAG ---------------------------------------------------------------------------------
class HandScores:
    """A CropScorer stand-in: fixed scores per box, in box order."""

    def __init__(self, scores):
        self.values = scores

    def scores(self, image, boxes, text):
        return np.asarray(self.values[:len(boxes)], np.float32)


def test_og_tag_takes_tags_best_grasp_inside_the_best_scoring_box():
    instance = -torch.ones((INPUT, INPUT), dtype=torch.int64)
    boxes = {0: (4, 4, 20, 20), 1: (36, 8, 60, 28), 2: (10, 40, 30, 60)}
    for k, (x0, y0, x1, y1) in boxes.items():
        instance[y0:y1, x0:x1] = k
    assert [b for _, b in instance_boxes(instance.numpy())] == list(boxes.values())
    assert best_box(list(boxes.values()), [0.1, 0.9, 0.3]) == boxes[1] and best_box([], []) is None
    batch = {"image": images(1), "instruction": [WORDS[1]], "instance": instance[None]}
    for winner in range(3):
        scores = [0.0, 0.0, 0.0]
        scores[winner] = 1.0
        og = OGTAG(tiny(fusion=TAG_FUSION), HandScores(scores))
        assert og.winning_boxes(batch) == [boxes[winner]]
        x0, y0, x1, y1 = boxes[winner]
        ranked = og.predict_samples(batch, top_k=3)[0]
        assert ranked and all(x0 <= g.x < x1 and y0 <= g.y < y1 for g in ranked)


def test_og_tag_evaluates_through_evaluate_with_masks(tmp_path_factory):
    root = reference_dataset(tmp_path_factory)
    tag = tiny(fusion=TAG_FUSION)
    head = ContrastiveHead(HIGH_CHANNELS, TinyText.sentence_dim, crop_size=CROP)
    data = GraspDataset(root, "scene", "test", image_size=INPUT, with_masks=True)
    report = evaluate(OGTAG(tag, CropScorer(tag.encoder, head)), data, max_samples=4)
    assert report.n == 4
    with pytest.raises(Exception, match="with_masks=True"):
        evaluate(OGTAG(tag, CropScorer(tag.encoder, head)), GraspDataset(root, "scene", "test", image_size=INPUT),
                 max_samples=1)


# ---- Grad-CAM, CLIP+TAG, the similarities -------------------------------------------------------
def text_features(n: int, dim: int) -> TextFeatures:
    return TextFeatures(torch.randn(n, dim), torch.randn(n, 3, dim), torch.ones(n, 3, dtype=torch.bool))


@pytest.mark.parametrize("make", ["head", "clip"])
def test_grad_cam_has_the_images_shape_and_is_non_negative(make):
    from open_clip.modified_resnet import AttentionPool2d

    torch.manual_seed(0)
    if make == "head":
        sim, high, text = ContrastiveHead(32, 16), torch.rand(3, 32, 2, 2), text_features(3, 16)
    else:  # CLIP's attention pool, small: 2 x 2 grid, 32 channels, a 16-d joint space
        sim, high, text = ClipSimilarity(AttentionPool2d(2, 32, 4, 16)), torch.rand(3, 32, 3, 3), text_features(3, 16)
    cams = grad_cam(sim, high, text, (INPUT, INPUT + 8))
    assert cams.shape == (3, INPUT, INPUT + 8) and float(cams.min()) >= 0.0 and float(cams.max()) > 0.0
    with torch.inference_mode():  # predict paths run under inference mode: Grad-CAM still works
        assert grad_cam(sim, high, text, (8, 8)).shape == (3, 8, 8)


def test_clip_tag_reranks_tags_candidates():
    tag = tiny(fusion=TAG_FUSION)
    head = ContrastiveHead(HIGH_CHANNELS, TinyText.sentence_dim, crop_size=CROP)
    batch = images(2)
    candidates = predict_grasps(tag, batch, ["x", "x"], top_k=10)
    ranked = predict_grasps(GradCamTAG(tag, head), batch, WORDS[:2], top_k=10)
    for ours, theirs in zip(ranked, candidates):
        assert sorted(g.to_array().tobytes() for g in ours) == \
            sorted(g.with_score(None).to_array().tobytes() for g in theirs)  # the same grasps, re-scored
        assert [g.score for g in ours] == sorted((g.score for g in ours), reverse=True)


def test_contrastive_head_learns_categories_and_round_trips(tmp_path):
    gen = torch.Generator().manual_seed(0)
    centres = torch.randn(3, HIGH_CHANNELS, generator=gen) * 3
    labels = ["knife", "mug", "spoon"] * 20
    pooled = torch.stack([centres[i % 3] for i in range(60)]) + 0.3 * torch.randn(60, HIGH_CHANNELS, generator=gen)
    encoder = FrozenEncoder(TinyVisual(), TinyText())
    head, info = train_head(pooled, labels, {c: c for c in labels}, encoder, CROP, seed=0, epochs=30)
    assert info["train_accuracy"] > 0.9 and info["categories"] == ["knife", "mug", "spoon"]
    again = ContrastiveHead.load(head.save(tmp_path / "head"))
    high = pooled[:4, :, None, None]
    assert torch.equal(again.image_embedding(high), head.image_embedding(high)) and again.crop_size == CROP


# ---- CLIPort-S ------------------------------------------------------------------------------
def test_cliport_s_shapes_gradients_and_saving(tmp_path):
    model = tiny(CLIPortS).train()
    reference = tiny(GraspCLIP)
    data = FakeGraspDataset(2)
    batch = collate_grasp_batch([data[0], data[1]])
    out = model(batch["image"], batch["instruction"])
    assert {k: v.shape for k, v in out.items()} == {k: v.shape for k, v in reference(batch["image"],
                                                                                       batch["instruction"]).items()}
    total, parts = model.loss(out, batch["maps"])
    total.backward()
    trainable = model.trainable_parameters()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in trainable)
    assert all(p.grad is None for p in model.encoder.parameters())
    gates = [model.fusion.gates[i].proj.weight.grad for i in range(3)]
    assert all(float(g.abs().sum()) > 0 for g in gates)  # the sentence reaches all three levels
    loaded = CLIPortS.from_pretrained(model.save_pretrained(tmp_path / "m"), encoder=model.encoder)
    model.eval()
    assert torch.allclose(loaded(batch["image"], batch["instruction"])["quality"],
                          model(batch["image"], batch["instruction"])["quality"])
    assert (tmp_path / "m" / "architecture.json").is_file()
