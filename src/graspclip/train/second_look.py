"""Fitting a model's second look (``graspclip.models.second_look``) on generated data.

    look = fit_second_look(model, objects_data="data/main", lists_data="data/rerank")
    look.save_pretrained(model_dir)

Three parts, each on what it needs and no more:

1. the crop classifier: a multinomial logistic regression (L2, full-batch L-BFGS) on crops around
   each visible object's ground-truth grasp centres (at most ``POINTS_PER_OBJECT``) in
   ``objects_data``'s scenes: what a predicted centre on that object looks like;
2. the wanted categories: a linear map of the sentence vector, by binary cross-entropy over the
   categories present in each sample's scene (its targets' categories are the positives), on
   ``lists_data``'s samples;
3. alpha and beta: the listwise softmax over each of ``lists_data``'s candidate lists where the
   order matters (some but not all of its top-K pass the metric), two numbers.

The objects and the lists come from other datasets than any that chooses or judges it.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np
import torch
import torch.nn.functional as F

from ..models.second_look import SecondLook, SecondLookConfig, crop_features, feature_dim, logit

POINTS_PER_OBJECT = 3
CLASSIFIER_C = 0.1  # inverse L2 strength per sample, as scikit-learn's C (flat from 0.02 to 0.5 on data/val)
WANT_EPOCHS = 300
WANT_LR = 1e-2
KEY_PX = 4  # candidate centres within this grid cell share one crop


def object_points(annotation: dict, instance: np.ndarray, rng: np.random.Generator):
    """(points (N, 2), categories [N]): up to POINTS_PER_OBJECT ground-truth grasp centres per visible object."""
    centres: dict[int, list] = {}
    for task in annotation["tasks"]:
        centres.setdefault(task["object"], []).extend((g[0], g[1]) for g in task["grasps"])
    points, cats = [], []
    for o in annotation["objects"]:
        if not centres.get(o["index"]) or not (instance == o["index"]).any():
            continue
        unique = np.unique(np.round(np.array(centres[o["index"]], np.float32), 1), axis=0)
        for row in rng.choice(len(unique), min(POINTS_PER_OBJECT, len(unique)), replace=False):
            points.append(unique[row])
            cats.append(o["category"])
    return np.array(points, np.float32).reshape(-1, 2), cats


def collect_objects(model, data, config: SecondLookConfig, scenes: int | None = None, side: str = "train",
                    log: Callable[[str], None] = print) -> tuple[torch.Tensor, torch.Tensor]:
    """Crop features and category indices (into ``config.categories``) of ``data``'s objects
    (``data``: a dataset directory, or several, each with ``scenes`` of its scenes)."""
    from ..data.reader import DatasetReader

    if isinstance(data, (list, tuple)):
        parts = [collect_objects(model, d, config, scenes, side, log) for d in data]
        return torch.cat([p[0] for p in parts]), torch.cat([p[1] for p in parts])
    reader = DatasetReader(data)
    ids = sorted({s["scene"] for s in reader.select("scene", side)})
    if scenes:
        ids = ids[:: max(1, len(ids) // scenes)][:scenes]
    index = {c: i for i, c in enumerate(config.categories)}
    rng, feats, labels, start = np.random.default_rng(0), [], [], time.time()
    for n, scene in enumerate(ids):
        points, cats = object_points(reader.annotations[scene], reader.instance_seg(scene), rng)
        if len(points):
            feats.append(crop_features(model, reader.rgb(scene), points, config.crop_side, config.crop_input))
            labels += [index[c] for c in cats]
        if n % 250 == 0:
            log(f"objects: {n} of {len(ids)} scenes, {len(labels)} crops, {time.time() - start:.0f} s")
    return torch.cat(feats), torch.tensor(labels)


def collect_lists(model, data, config: SecondLookConfig, limit: int | None = None, side: str = "train",
                  log: Callable[[str], None] = print) -> dict[str, torch.Tensor]:
    """The model's top-K on ``data``'s samples (evenly spaced, as ``graspclip eval`` picks them), with
    each candidate's crop features, quality and metric result, each sample's sentence vector, its
    targets' categories and the categories in its scene."""
    from ..data.dataset import GraspDataset
    from ..evaluate import EVAL_SEED, evenly_spaced
    from ..grasp import Grasp
    from ..metrics import grasp_success

    ds = GraspDataset(data, "scene", side=side, image_size=model.config.input_size, seed=EVAL_SEED, fit="letterbox")
    reader, k = ds.reader, config.top_k
    index = {c: i for i, c in enumerate(config.categories)}
    rows: dict[str, list] = {key: [] for key in ("features", "quality", "ok", "sentence", "want", "present")}
    scene, start = None, time.time()
    for n, i in enumerate(evenly_spaced(len(ds), limit)):
        item = ds[i]
        meta = item["meta"]
        if meta["scene"] != scene:
            scene = meta["scene"]
            rgb, instance = reader.rgb(scene), reader.instance_seg(scene)
            encoding, cache = model.encode_image(rgb), {}
            present = torch.zeros(len(index), dtype=torch.bool)
            present[[index[o["category"]] for o in reader.annotations[scene]["objects"]
                     if (instance == o["index"]).any()]] = True
        ranked = model.predict(encoding, item["instruction"], top_k=k)
        gts = [item["letterbox"].to_original(Grasp.from_array(r)) for r in item["grasps"].tolist()]
        keys = [(round(g.x / KEY_PX), round(g.y / KEY_PX)) for g in ranked]
        new = sorted(set(keys) - set(cache))
        if new:
            found = crop_features(model, rgb, np.array(new, np.float32) * KEY_PX, config.crop_side, config.crop_input)
            cache.update(zip(new, found))
        feats = torch.zeros(k, feature_dim(model.encoder.channels))
        quality, ok = torch.full((k,), -1.0), torch.zeros(k, dtype=torch.bool)  # quality -1: no candidate
        for j, (g, key) in enumerate(zip(ranked, keys)):
            feats[j], quality[j], ok[j] = cache[key], g.score, grasp_success(g, gts)
        want = torch.zeros(len(index), dtype=torch.bool)
        want[[index[t["category"]] for t in meta["targets"]]] = True
        for key, value in (("features", feats), ("quality", quality), ("ok", ok), ("want", want), ("present", present),
                           ("sentence", model.encode_text([item["instruction"]]).sentence[0].float().cpu())):
            rows[key].append(value)
        if n % 500 == 0:
            log(f"lists: {n + 1} samples, {time.time() - start:.0f} s")
    return {key: torch.stack(v) for key, v in rows.items()}


def fit_classifier(look: SecondLook, features: torch.Tensor, labels: torch.Tensor, C: float = CLASSIFIER_C) -> None:
    """Standardise, then a multinomial logistic regression: mean loss + ||W||^2 / (2 C N), as scikit-learn's."""
    mean, std = features.mean(0), features.std(0)
    std = torch.where(std > 1e-8, std, torch.ones_like(std))  # dead channels stay 0
    x = (features - mean) / std
    layer = look.classify
    torch.nn.init.zeros_(layer.weight)
    torch.nn.init.zeros_(layer.bias)
    opt = torch.optim.LBFGS(layer.parameters(), max_iter=500, line_search_fn="strong_wolfe")

    def closure():
        opt.zero_grad()
        loss = F.cross_entropy(layer(x), labels) + layer.weight.square().sum() / (2 * C * len(x))
        loss.backward()
        return loss

    opt.step(closure)
    look.feature_mean.copy_(mean)
    look.feature_std.copy_(std)


def fit_want(look: SecondLook, sentence: torch.Tensor, want: torch.Tensor, present: torch.Tensor) -> None:
    torch.manual_seed(0)
    layer, m = look.want, present.float()
    opt = torch.optim.Adam(layer.parameters(), lr=WANT_LR)
    for _ in range(WANT_EPOCHS):
        loss = (F.binary_cross_entropy_with_logits(layer(sentence), want.float(), reduction="none") * m).sum() / m.sum()
        opt.zero_grad()
        loss.backward()
        opt.step()


def fit_weights(look: SecondLook, lists: dict[str, torch.Tensor], match: torch.Tensor | None = None) -> None:
    """alpha and beta by the listwise softmax over the lists where the order matters. ``match``: the
    candidates' (N, K) log-match, if not the look's own (e.g. cross-fitted, from classifiers that never
    saw these candidates)."""
    if match is None:
        with torch.no_grad():
            match = look.match(lists["features"], lists["sentence"])
    lq, ok, valid = logit(lists["quality"]), lists["ok"], lists["quality"] >= 0
    keep = ok.any(1) & ~ok.all(1)
    ab = torch.tensor([1.0, 0.0], requires_grad=True)
    opt = torch.optim.LBFGS([ab], max_iter=200)

    def closure():
        opt.zero_grad()
        s = (ab[0] * lq + ab[1] * match).masked_fill(~valid, -1e9)[keep]
        loss = (torch.logsumexp(s, 1) - torch.logsumexp(s.masked_fill(~ok[keep], -1e9), 1)).mean()
        loss.backward()
        return loss

    opt.step(closure)
    look.config.alpha, look.config.beta = (float(v) for v in ab.detach())


def fit_second_look(model, objects_data, lists_data, config: SecondLookConfig | None = None,
                    object_scenes: int | None = None, list_limit: int | None = None,
                    log: Callable[[str], None] = print) -> tuple[SecondLook, dict]:
    """A fitted second look for ``model``, and its fit's numbers (lists' top-1 before and after)."""
    from ..ontology import load_ontology

    config = config or SecondLookConfig()
    config.categories = list(load_ontology().categories)
    look = SecondLook(config, feature_dim(model.encoder.channels), model.encoder.sentence_dim)
    features, labels = collect_objects(model, objects_data, config, object_scenes, log=log)
    fit_classifier(look, features, labels)
    lists = collect_lists(model, lists_data, config, list_limit, log=log)
    fit_want(look, lists["sentence"], lists["want"], lists["present"])
    fit_weights(look, lists)
    with torch.no_grad():
        s = look.scores(lists["quality"], look.match(lists["features"], lists["sentence"]))
        pick = s.masked_fill(lists["quality"] < 0, -1e9).argmax(1)
    ok = lists["ok"]
    report = {"object_crops": len(labels), "lists": len(ok), "alpha": config.alpha, "beta": config.beta,
              "lists_top1": float(ok[:, 0].float().mean()),
              "lists_top1_reranked": float(ok[torch.arange(len(ok)), pick].float().mean())}
    return look.eval(), report
