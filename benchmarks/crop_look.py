"""A second, zoomed look at the model's top-K grasp centres: does it pick the right object more often?

    # 1. what a fixed-size crop around a point on an object knows of its category (and the whole image, there)
    .venv/bin/python benchmarks/crop_look.py objects --data data/main --scenes 600 --out /tmp/obj_main.npz
    .venv/bin/python benchmarks/crop_look.py objects --data data/val --side train --out /tmp/obj_val.npz
    .venv/bin/python benchmarks/crop_look.py probe --train /tmp/obj_main.npz --test /tmp/obj_val.npz
    # 2. the model's top-K on a dataset, each centre seen in its own crop
    .venv/bin/python benchmarks/crop_look.py candidates --model src/graspclip/assets/model --data data/rerank \
        --limit 4000 --out /tmp/cand_rerank.npz
    # 3. rerank: crop classifier (on 1's objects) x what the sentence asks for (on the candidates' sentences)
    .venv/bin/python benchmarks/crop_look.py crops --candidates /tmp/cand_val.npz --out /tmp/crops_val.npz
    .venv/bin/python benchmarks/crop_look.py fit --objects /tmp/obj_main.npz --train /tmp/crops_rerank.npz \
        --eval /tmp/crops_val.npz --k 3
    # 4. a look fitted by `graspclip second-look` on the same candidates
    .venv/bin/python benchmarks/crop_look.py check --look DIR --eval /tmp/crops_val.npz

A crop is the square of ``--crop-side`` original pixels centred on the point (grey beyond the edge),
fed to the frozen EfficientNet-Lite0 at ``--crop-input`` px; its features are
``graspclip.models.second_look.centre_features``. ``objects`` takes its points from each visible object's
ground-truth grasp centres (what a predicted centre looks like; ``graspclip.train.second_look.object_points``), and also reads the whole image's frozen maps there (at the model's input size) for the
comparison. The reranker's score of candidate k for sentence s is
``alpha * logit(q_k) + beta * log(sum_c P_crop(c | k) * P_want(c | s))``: P_crop a logistic regression
on the objects' crops, P_want a linear map of the sentence vector trained on the candidates' samples
(targets' categories against the other categories in the scene); only alpha and beta are fitted on the
candidates' lists, so the reranker has almost nothing to overfit.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch
import torch.nn.functional as F

os.environ.setdefault("MUJOCO_GL", "egl")



# ---- crops and their features -------------------------------------------------------------------
def read_at(fmap: torch.Tensor, xy: np.ndarray, size: int) -> torch.Tensor:
    """(B, C, h, w) maps read bilinearly at (B, 2) input-pixel points -> (B, C)."""
    grid = torch.as_tensor(xy, dtype=torch.float32).reshape(-1, 1, 1, 2) / size * 2 - 1
    return F.grid_sample(fmap, grid, align_corners=False)[:, :, 0, 0]


class CropLook:
    """Features of fixed-size crops centred on points, from the frozen EfficientNet-Lite0."""

    def __init__(self, crop_side: int, crop_input: int, batch: int = 16):
        from graspclip.models.efficientnet import EfficientNetLite0

        self.trunk = EfficientNetLite0(pretrained=True).eval()
        self.side, self.input, self.batch = crop_side, crop_input, batch

    @torch.inference_mode()
    def __call__(self, rgb: np.ndarray, points: np.ndarray) -> np.ndarray:
        from graspclip.models.second_look import centre_features, crop_batch, feature_dim

        out = []
        for j in range(0, len(points), self.batch):
            images = crop_batch(rgb, points[j:j + self.batch], self.side, self.input)
            v = self.trunk(images)
            out.append(centre_features(v.mid, v.high).numpy())
        return np.concatenate(out) if out else np.zeros((0, feature_dim(self.trunk.channels)), np.float32)


def whole_image_reader(input_size: int):
    """rgb, points -> the frozen whole-image /16 and /32 maps read at the points (letterboxed as predict does)."""
    from graspclip.inference import letterbox
    from graspclip.models.efficientnet import EfficientNetLite0

    trunk = EfficientNetLite0(pretrained=True).eval()

    @torch.inference_mode()
    def read(rgb: np.ndarray, points: np.ndarray) -> np.ndarray:
        canvas, t = letterbox(rgb, input_size)
        v = trunk(torch.from_numpy(canvas).permute(2, 0, 1).float().div_(255.0)[None])
        xy = points * t.scale + np.array(t.offset, np.float32)
        n = len(points)
        return torch.cat([read_at(v.mid.expand(n, -1, -1, -1), xy, input_size),
                          read_at(v.high.expand(n, -1, -1, -1), xy, input_size)], 1).numpy()

    return read


# ---- 1. objects ---------------------------------------------------------------------------------
def cmd_objects(a) -> None:
    from graspclip.data.reader import DatasetReader
    from graspclip.train.second_look import object_points

    reader = DatasetReader(a.data)
    scenes = sorted({s["scene"] for s in reader.select("scene", a.side)})
    if a.scenes:
        scenes = scenes[:: max(1, len(scenes) // a.scenes)][: a.scenes]
    look, whole = CropLook(a.crop_side, a.crop_input), whole_image_reader(a.input_size)
    rng = np.random.default_rng(0)
    rows = {"crop": [], "whole": [], "category": [], "scene": []}
    start = time.time()
    for n, scene in enumerate(scenes):
        rgb = reader.rgb(scene)
        points, cats = object_points(reader.annotations[scene], reader.instance_seg(scene), rng)
        if not len(points):
            continue
        rows["crop"].append(look(rgb, points))
        rows["whole"].append(whole(rgb, points))
        rows["category"].append(np.array(cats))
        rows["scene"].append(np.full(len(cats), scene))
        if n % 100 == 0:
            print(f"{n} scenes, {sum(map(len, rows['scene']))} points, {time.time() - start:.0f} s", flush=True)
    np.savez_compressed(a.out, **{k: np.concatenate(v) for k, v in rows.items()},
                        meta=np.array([a.data, a.side, str(a.crop_side), str(a.crop_input), str(a.input_size)]))
    print(f"{a.out}: {sum(map(len, rows['scene']))} points of {len(scenes)} scenes, {time.time() - start:.0f} s")


def fit_classifier(x: np.ndarray, y: np.ndarray, C: float):
    """Standardise + multinomial logistic regression -> its predict_proba."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return make_pipeline(StandardScaler(), LogisticRegression(C=C, max_iter=3000)).fit(x, y).predict_proba


def cmd_probe(a) -> None:
    from graspclip.metrics import success_rate

    train, test = np.load(a.train), np.load(a.test)
    for name in ("whole", "crop", "both"):
        pick = (lambda d: np.concatenate([d["whole"], d["crop"]], 1)) if name == "both" else (lambda d: d[name])
        proba = fit_classifier(pick(train), train["category"], a.C)
        right = proba.__self__.classes_[proba(pick(test)).argmax(1)] == test["category"]
        r = success_rate(right)
        print(f"{name:6s} {100 * r.rate:5.1f} % [{100 * r.ci_low:.1f}, {100 * r.ci_high:.1f}] of {r.n} points")


# ---- 2. candidates ------------------------------------------------------------------------------
def cmd_candidates(a) -> None:
    from graspclip.data.dataset import GraspDataset, has_masks
    from graspclip.evaluate import EVAL_SEED, evenly_spaced
    from graspclip.grasp import Grasp
    from graspclip.metrics import grasp_success
    from graspclip.models import GraspCLIP

    torch.set_num_threads(a.threads)
    model = GraspCLIP.from_pretrained(a.model).eval()
    ds = GraspDataset(a.data, "scene", side=a.side, image_size=model.config.input_size, seed=EVAL_SEED,
                      fit="letterbox", with_masks=has_masks(a.data, "scene", a.side))
    reader = ds.reader
    categories = sorted({o["category"] for ann in reader.annotations for o in ann["objects"]})
    index = {c: i for i, c in enumerate(categories)}
    rows = {k: [] for k in ("xy", "q", "ok", "under", "sent", "want", "present", "scene")}
    scene, encoding, start = None, None, time.time()
    for n, i in enumerate(evenly_spaced(len(ds), a.limit)):
        item = ds[i]
        meta = item["meta"]
        if meta["scene"] != scene:
            scene, instance = meta["scene"], reader.instance_seg(meta["scene"])
            encoding = model.encode_image(reader.rgb(scene))
            objects = {o["index"]: o["category"] for o in reader.annotations[scene]["objects"]}
            present = np.zeros(len(categories), bool)
            present[[index[c] for o, c in objects.items() if (instance == o).any()]] = True
        ranked = model.predict(encoding, item["instruction"], top_k=a.k)
        to_original = item["letterbox"].to_original
        gts = [to_original(Grasp.from_array(r)) for r in item["grasps"].tolist()]
        xy, q = np.zeros((a.k, 2), np.float32), np.full(a.k, -1.0, np.float32)  # q = -1: no candidate
        ok, under = np.zeros(a.k, bool), np.full(a.k, -1)
        for j, g in enumerate(ranked):
            xy[j], q[j], ok[j] = (g.x, g.y), g.score, grasp_success(g, gts)
            yi, xi = min(int(g.y), instance.shape[0] - 1), min(int(g.x), instance.shape[1] - 1)
            under[j] = index[objects[instance[yi, xi]]] if instance[yi, xi] in objects else -1
        want = np.zeros(len(categories), bool)
        want[[index[t["category"]] for t in meta["targets"]]] = True
        sent = model.encode_text([item["instruction"]]).sentence[0].numpy()
        for key, value in (("xy", xy), ("q", q), ("ok", ok), ("under", under), ("sent", sent),
                           ("want", want), ("present", present), ("scene", scene)):
            rows[key].append(value)
        if n % 250 == 0:
            ok_ = np.stack(rows["ok"])
            print(f"{n + 1} samples, {time.time() - start:.0f} s: top-1 {ok_[:, 0].mean():.3f}", flush=True)
    np.savez_compressed(a.out, categories=np.array(categories), data=np.array(str(a.data)),
                        **{k: np.stack(v) if k != "scene" else np.array(v) for k, v in rows.items()})
    print(f"{a.out}: {len(rows['ok'])} samples, {time.time() - start:.0f} s")


def cmd_crops(a) -> None:
    """A candidates file + each candidate centre's crop features (``crop``) -> ``--out``."""
    from graspclip.data.reader import DatasetReader
    from graspclip.models.second_look import feature_dim
    from graspclip.train.second_look import KEY_PX

    d = dict(np.load(a.candidates))
    reader, look = DatasetReader(str(d["data"])), CropLook(a.crop_side, a.crop_input)
    width = feature_dim(look.trunk.channels)
    crop, start = np.zeros(d["xy"].shape[:2] + (width,), np.float32), time.time()
    for scene in np.unique(d["scene"]):
        rows = np.nonzero(d["scene"] == scene)[0]
        keys = np.round(d["xy"][rows] / KEY_PX).astype(int).reshape(-1, 2)  # candidates sharing a cell share a crop
        unique, inverse = np.unique(keys, axis=0, return_inverse=True)
        feats = look(reader.rgb(int(scene)), unique.astype(np.float32) * KEY_PX)
        crop[rows] = feats[inverse.reshape(-1)].reshape(len(rows), d["xy"].shape[1], -1)
    np.savez_compressed(a.out, crop=crop, **d)
    print(f"{a.out}: {len(crop)} samples, {time.time() - start:.0f} s")


# ---- 3. the reranker ----------------------------------------------------------------------------
def lists_of(d, k: int) -> dict:
    """A candidates file (with ``crop``) as ``graspclip.train.second_look.collect_lists`` returns lists."""
    t = lambda key: torch.tensor(d[key])  # noqa: E731
    return {"features": t("crop")[:, :k], "quality": t("q")[:, :k], "ok": t("ok")[:, :k], "sentence": t("sent"),
            "want": t("want"), "present": t("present")}


def reranked(look, d) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of candidates file ``d``: (the model's top-1 passes, the reranked top-1 passes)."""
    lists = lists_of(d, look.config.top_k)
    with torch.no_grad():
        s = look.scores(lists["quality"], look.match(lists["features"], lists["sentence"]))
    pick = s.masked_fill(lists["quality"] < 0, -1e9).argmax(1)
    ok = lists["ok"]
    return ok[:, 0].float().numpy(), ok[torch.arange(len(ok)), pick].float().numpy()


def report(look, path: str) -> None:
    from rerank_fit import scene_interval

    d = np.load(path)
    base, re = reranked(look, d)
    low, high = scene_interval(re - base, d["scene"])
    print(f"{path}: n {len(base)}, model's order {100 * base.mean():.2f} %, reranked {100 * re.mean():.2f} %, "
          f"difference {100 * (re - base).mean():+.2f} [{100 * low:+.2f}, {100 * high:+.2f}] points "
          f"(scenes resampled); any of {look.config.top_k} {100 * d['ok'][:, :look.config.top_k].any(1).mean():.1f} %")


def cmd_fit(a) -> None:
    """The package's second look with scikit-learn's classifier (the first version) on these files."""
    from graspclip.models.second_look import SecondLook, SecondLookConfig
    from graspclip.train.second_look import fit_want, fit_weights

    objects, train = np.load(a.objects), np.load(a.train)
    categories = [str(c) for c in train["categories"]]
    x, y = objects["crop"], objects["category"]
    if a.with_candidates:  # the training lists' own crops too, named by the object under each centre
        on = train["under"][:, :a.k] >= 0
        x = np.concatenate([x, train["crop"][:, :a.k][on]])
        y = np.concatenate([y, np.array(categories)[train["under"][:, :a.k][on]]])
    clf = fit_classifier(x, y, a.C)
    look = SecondLook(SecondLookConfig(categories=categories, top_k=a.k), x.shape[1], train["sent"].shape[1])
    with torch.no_grad():  # the pipeline's scaler and regression as the look's layers (unseen categories: never)
        scaler, lr = clf.__self__.steps[0][1], clf.__self__.steps[1][1]
        look.feature_mean.copy_(torch.tensor(scaler.mean_))
        look.feature_std.copy_(torch.tensor(scaler.scale_))
        look.classify.weight.zero_()
        look.classify.bias.fill_(-1e4)
        rows = [categories.index(str(c)) for c in lr.classes_]
        look.classify.weight[rows] = torch.tensor(lr.coef_, dtype=torch.float32)
        look.classify.bias[rows] = torch.tensor(lr.intercept_, dtype=torch.float32)
    lists = lists_of(train, a.k)
    fit_want(look, lists["sentence"], lists["want"], lists["present"])
    fit_weights(look, lists)
    print(f"alpha {look.config.alpha:.3f}, beta {look.config.beta:.3f} (fitted on {a.train})")
    for path in [a.train] + a.eval:
        report(look, path)


def cmd_crossfit(a) -> None:
    """The classifier on the objects' crops and on the training lists' own candidate crops, with alpha and
    beta fitted on cross-fitted matches (each fold of scenes scored by a classifier that never saw it),
    beside the objects-only and the in-sample fits, on the same files."""
    from dataclasses import replace

    from graspclip.models.second_look import SecondLook, SecondLookConfig
    from graspclip.train.second_look import fit_classifier as fit_linear
    from graspclip.train.second_look import fit_want, fit_weights

    objects, train = np.load(a.objects), np.load(a.train)
    categories = [str(c) for c in train["categories"]]
    index = {c: i for i, c in enumerate(categories)}
    ox = torch.tensor(objects["crop"])
    oy = torch.tensor([index[str(c)] for c in objects["category"]])
    lists, k = lists_of(train, a.k), a.k
    under = torch.tensor(train["under"][:, :k])
    on = under >= 0  # candidates on an object: named by the object under the centre
    n = len(under)

    def look_on(samples: torch.Tensor, C: float) -> SecondLook:
        look = SecondLook(SecondLookConfig(categories=categories, top_k=k), ox.shape[1], lists["sentence"].shape[1])
        m = on & samples[:, None]
        fit_linear(look, torch.cat([ox, lists["features"][m]]), torch.cat([oy, under[m]]), C)
        return look

    scenes = np.unique(train["scene"])
    fold_of = dict(zip(scenes, np.random.default_rng(0).permutation(len(scenes)) % a.folds))
    fold = torch.tensor([fold_of[s] for s in train["scene"]])
    base = look_on(torch.zeros(n, dtype=torch.bool), a.C)
    fit_want(base, lists["sentence"], lists["want"], lists["present"])
    fit_weights(base, lists)
    looks = {"objects only": base}
    for C in a.joint_C:
        joint = look_on(torch.ones(n, dtype=torch.bool), C)
        joint.want.load_state_dict(base.want.state_dict())
        match = torch.zeros(n, k)
        for f in range(a.folds):
            part = look_on(fold != f, C)
            part.want.load_state_dict(base.want.state_dict())
            with torch.no_grad():
                match[fold == f] = part.match(lists["features"][fold == f], lists["sentence"][fold == f])
        insample = SecondLook(replace(joint.config), ox.shape[1], lists["sentence"].shape[1])
        insample.load_state_dict(joint.state_dict())
        fit_weights(insample, lists)
        fit_weights(joint, lists, match)
        looks[f"with candidates, C {C}, in-sample weights"] = insample
        looks[f"with candidates, C {C}, cross-fitted weights"] = joint
    for name, look in looks.items():
        print(f"{name}: alpha {look.config.alpha:.3f}, beta {look.config.beta:.3f}")
        for path in a.eval:
            d = np.load(path)
            u = torch.tensor(d["under"][:, :k])
            with torch.no_grad():
                named = look.category_log_probs(torch.tensor(d["crop"][:, :k])).argmax(-1)
            print(f"  candidate crops named right {100 * (named == u)[u >= 0].float().mean():.1f} %")
            report(look, path)


def cmd_check(a) -> None:
    """A saved second look (``graspclip second-look``) on candidates files."""
    from graspclip.models.second_look import SecondLook

    look = SecondLook.from_pretrained(a.look)
    print(f"{a.look}: alpha {look.config.alpha:.3f}, beta {look.config.beta:.3f}, top {look.config.top_k}")
    for path in a.eval:
        report(look, path)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    for name in ("objects", "candidates", "crops"):
        s = sub.add_parser(name)
        s.add_argument("--out", required=True)
        s.add_argument("--threads", type=int, default=2)
        if name != "crops":
            s.add_argument("--data", required=True)
            s.add_argument("--side", default="train")
        if name != "candidates":
            s.add_argument("--crop-side", type=int, default=128, help="crop side in original pixels")
            s.add_argument("--crop-input", type=int, default=224, help="the crop's side as fed to the encoder")
    sub.choices["crops"].add_argument("--candidates", required=True, help="a candidates file")
    sub.choices["objects"].add_argument("--scenes", type=int, help="evenly spaced scenes (default all)")
    sub.choices["objects"].add_argument("--input-size", type=int, default=320, help="the whole image's input size")
    c = sub.choices["candidates"]
    c.add_argument("--model", required=True)
    c.add_argument("--limit", type=int)
    c.add_argument("--k", type=int, default=5)
    s = sub.add_parser("probe")
    s.add_argument("--train", required=True)
    s.add_argument("--test", required=True)
    s.add_argument("--C", type=float, default=0.1)
    for name, k in (("fit", 5), ("crossfit", 3)):  # the reranker's fits: objects, training lists, eval lists
        s = sub.add_parser(name)
        s.add_argument("--objects", required=True)
        s.add_argument("--train", required=True)
        s.add_argument("--eval", nargs="*", default=[])
        s.add_argument("--k", type=int, default=k)
        s.add_argument("--C", type=float, default=0.1)
    s = sub.choices["fit"]
    s.add_argument("--with-candidates", action="store_true", help="train the classifier on --train's crops too")
    s = sub.choices["crossfit"]
    s.add_argument("--joint-C", type=float, nargs="+", default=[0.1])
    s.add_argument("--folds", type=int, default=5)
    s = sub.add_parser("check")
    s.add_argument("--look", required=True, help="a directory with a saved second look")
    s.add_argument("--eval", nargs="+", required=True, help="candidates files with crops")
    a = p.parse_args()
    torch.set_num_threads(getattr(a, "threads", 2))
    {"objects": cmd_objects, "candidates": cmd_candidates, "crops": cmd_crops, "probe": cmd_probe,
     "fit": cmd_fit, "crossfit": cmd_crossfit, "check": cmd_check}[a.command](a)


if __name__ == "__main__":
    main()
