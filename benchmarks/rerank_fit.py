"""Would a second look at the top-K peaks pick better? Step 2: fit a reranker and measure it.

    .venv/bin/python benchmarks/rerank_fit.py --train /tmp/candidates.npz --epochs 40 [--parts mid,high]

A listwise reranker (score = alpha * logit(quality) + MLP(point features, sentence, logit(quality)),
the MLP's last layer zero-initialised so it starts as the model's own order) is trained on the
candidates of ``benchmarks/rerank_collect.py`` with a softmax over each sample's K candidates. A
fifth of the training scenes are held out; the printed holdout top-1 is its best epoch's, so it is
optimistic. ``--eval`` files (other datasets' candidates) are reranked by that epoch's weights, with
the paired difference and its 95 % scene-resampling interval.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from torch import nn

HOLDOUT_FRACTION = 0.2
BATCH = 256
RESAMPLES = 2000


def load(files, parts: str, k: int):
    data = [np.load(f) for f in files]
    feats = np.concatenate([d["feats"] for d in data])[:, :k]
    if parts != "all":
        names, widths = [str(n) for n in data[0]["part_names"]], data[0]["part_widths"]
        ends = np.cumsum(widths)
        slices = {n: slice(e - w, e) for n, w, e in zip(names, widths, ends)}
        feats = np.concatenate([feats[..., slices[p]] for p in parts.split(",")], -1)
    cat = lambda key: np.concatenate([d[key] for d in data])  # noqa: E731
    return (torch.tensor(feats), torch.tensor(cat("q")[:, :k]), torch.tensor(cat("ok")[:, :k]),
            torch.tensor(cat("sent")), cat("scene"))


class Reranker(nn.Module):
    def __init__(self, feature_dim: int, sentence_dim: int, hidden: int, dropout: float):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(feature_dim + sentence_dim + 1, hidden), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(hidden, 1))
        nn.init.zeros_(self.mlp[-1].weight)
        nn.init.zeros_(self.mlp[-1].bias)
        self.alpha = nn.Parameter(torch.tensor(1.0))

    def forward(self, feats, quality, sentence):
        lq = torch.logit(quality.clamp(1e-6, 1 - 1e-6))
        x = torch.cat([feats, sentence[:, None].expand(-1, feats.shape[1], -1), lq[..., None]], -1)
        return (self.alpha * lq + self.mlp(x)[..., 0]).masked_fill(quality < 0, -1e9)  # q < 0: no candidate


def picked(model, feats, quality, ok, sentence) -> torch.Tensor:
    model.eval()
    with torch.no_grad():
        pick = model(feats, quality, sentence).argmax(1)
    model.train()
    return ok[torch.arange(len(ok)), pick]


def scene_interval(diff: np.ndarray, scenes: np.ndarray) -> tuple[float, float]:
    names, sid = np.unique(scenes, return_inverse=True)
    sums, counts = np.bincount(sid, diff, len(names)), np.bincount(sid, None, len(names))
    rng, draws = np.random.default_rng(1), []
    for _ in range(RESAMPLES):
        w = np.bincount(rng.integers(0, len(names), len(names)), None, len(names))
        draws.append((w * sums).sum() / (w * counts).sum())
    low, high = np.percentile(draws, [2.5, 97.5])
    return float(low), float(high)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--train", nargs="+", required=True)
    p.add_argument("--eval", nargs="*", default=[])
    p.add_argument("--parts", default="all", help="comma-separated feature groups (rerank_collect.py's names)")
    p.add_argument("--k", type=int, default=8)
    p.add_argument("--hidden", type=int, default=128)
    p.add_argument("--dropout", type=float, default=0.2)
    p.add_argument("--wd", type=float, default=1e-3)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--epochs", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    torch.manual_seed(a.seed)

    feats, quality, ok, sentence, scenes = load(a.train, a.parts, a.k)
    flat = feats.reshape(-1, feats.shape[-1])
    mean, std = flat.mean(0), flat.std(0) + 1e-5
    feats = (feats - mean) / std
    names = np.unique(scenes)
    held = set(np.random.default_rng(0).choice(names, int(len(names) * HOLDOUT_FRACTION), replace=False))
    hold = torch.tensor([s in held for s in scenes])
    informative = ok.any(1) & ~ok.all(1)  # a list where the order can matter
    train = torch.nonzero(~hold & informative)[:, 0]
    print(f"{len(ok)} samples, {len(train)} informative training lists, {int(hold.sum())} held out; "
          f"top-1 {ok[:, 0].float().mean():.3f}, any of {a.k} {ok.any(1).float().mean():.3f}")

    model = Reranker(feats.shape[-1], sentence.shape[-1], a.hidden, a.dropout)
    opt = torch.optim.AdamW(model.parameters(), lr=a.lr, weight_decay=a.wd)
    best, best_epoch, best_state = -1.0, -1, None
    for epoch in range(a.epochs):
        order = train[torch.randperm(len(train))]
        for j in range(0, len(order), BATCH):
            b = order[j:j + BATCH]
            scores = model(feats[b], quality[b], sentence[b])
            loss = (torch.logsumexp(scores, 1) - torch.logsumexp(scores.masked_fill(~ok[b], -1e9), 1)).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        rate = picked(model, feats[hold], quality[hold], ok[hold], sentence[hold]).float().mean().item()
        if rate > best:
            best, best_epoch, best_state = rate, epoch, {k: v.clone() for k, v in model.state_dict().items()}
    print(f"holdout: model's order {ok[hold][:, 0].float().mean():.4f}, reranked {best:.4f} (best epoch {best_epoch})")
    model.load_state_dict(best_state)
    for path in a.eval:
        f2, q2, ok2, s2, sc2 = load([path], a.parts, a.k)
        reranked, base = picked(model, (f2 - mean) / std, q2, ok2, s2).float(), ok2[:, 0].float()
        diff = (reranked - base).numpy()
        low, high = scene_interval(diff, sc2)
        print(f"{path}: n {len(base)}, model's order {base.mean():.4f}, reranked {reranked.mean():.4f}, "
              f"difference {100 * diff.mean():+.2f} [{100 * low:+.2f}, {100 * high:+.2f}] points, "
              f"any of {a.k} {ok2.any(1).float().mean():.4f}")


if __name__ == "__main__":
    main()
