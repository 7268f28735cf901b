"""Training throughput (samples/s) with cached encoder features vs without, and success per split.

    .venv/bin/python benchmarks/bench_train.py --scenes 24 --steps 20 --batch-size 4 --threads 1
    .venv/bin/python benchmarks/bench_train.py --data DIR --eval-model RUN/best   # success per split
    .venv/bin/python benchmarks/bench_train.py --data DIR --compare-step --steps 30 --batch-size 8 --threads 1

``--compare-step``: one cached-feature training step (data loading and target encoding, forward,
loss, backward, Adam) the old way (dense 120-bin angle targets and the full angle map) beside the
new way (sparse angle targets, angle head at grasp pixels only), alternating on the same batches
with the same weights, and checks that both give the same loss and gradients.

Throughput: runs of the real training loop (``graspclip.train.Trainer``) over the same steps of
the same data, cpu preset, ``--encoder`` (default offline), no validation and no checkpoints:

* ``no cache``    the frozen encoders run on every step
* ``cache, cold`` the first run with an empty cache (it computes and writes the features)
* ``cache, warm`` the same steps again with every feature on disk (repeated runs, ablations)

After an untimed warm-up and the cold run, no-cache and warm runs alternate ``--repeats`` times.
samples/s is the median over all their steps (robust to other load on a shared machine) and
overall (all samples / all time, start-up included). "no cache" still keeps text features in the
model's own in-memory LRU, so the difference is the visual encoder. The dataset is ``--data`` or,
if not given, ``--scenes`` freshly generated 320-px scenes; if scene rendering is unavailable,
synthetic images of the same size.
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

SCENE_SIZE = 320  # the dataset's native size (the cpu preset resizes to 224)


def machine_info() -> str:
    import torch

    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = " ".join(f"{x:.1f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "none"
    return (f"{cpu}; {os.cpu_count()} logical cores; load average {load}; GPU {gpu}; python "
            f"{platform.python_version()}; torch {torch.__version__}, {torch.get_num_threads()} threads")


def dataset_dir(args, workdir: Path) -> tuple[Path | None, str]:
    if args.data:
        return Path(args.data), f"dataset {args.data}"
    import subprocess

    root = workdir / "data"
    # In a child process: a GL context in this one makes the later torch / triton imports crash.
    cmd = [sys.executable, "-m", "graspclip.cli", "data", "generate", "--out", str(root), "--scenes",
           str(args.scenes), "--seed", "0", "--image-size", str(SCENE_SIZE), "--no-progress"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:  # no GL / MuJoCo on this machine: fall back to synthetic images
        print(f"scene generation unavailable ({proc.stderr.strip()[-300:]}); using synthetic images", file=sys.stderr)
        return None, f"{args.scenes * 20} synthetic samples"
    return root, f"{args.scenes} generated {SCENE_SIZE}-px scenes (seed 0)"


class SyntheticDataset:
    """GraspDataset-shaped items: random images with one random grasp each, at the model's sizes."""

    def __init__(self, n: int, model, seed: int = 0):
        import numpy as np

        self.n, self.model, self.rng_seed = n, model, seed
        self._np = np

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> dict:
        import torch

        from graspclip.grasp import Grasp

        rng = self._np.random.default_rng([self.rng_seed, i])
        s, m = self.model.config.input_size, self.model.config.map_size
        g = Grasp(*rng.uniform(0.2 * s, 0.8 * s, 2), rng.uniform(-1.5, 1.5), rng.uniform(10, 40), 14.0)
        maps = self.model.codec.encode([g], (s, s), (m, m))
        return {"image": torch.from_numpy(rng.random((3, s, s), dtype=self._np.float32)),
                "instruction": f"use the tool number {i % 17} to do task {i % 5}",
                "grasps": torch.tensor(g.to_array(), dtype=torch.float32)[None], "meta": {},
                "maps": {"quality": torch.from_numpy(maps["quality"])[None], "angle": torch.from_numpy(maps["angle"]),
                         "width": torch.from_numpy(maps["width"])[None]}}


def throughput(args, workdir: Path, data: Path | None) -> list[tuple[str, float, float]]:
    """(mode, median samples/s per step, overall samples/s) for each feature mode."""
    from graspclip.train import TrainConfig, Trainer, build_model

    base = TrainConfig(data=str(data) if data else None, split="scene", steps=args.steps, batch_size=args.batch_size,
                       eval_every=0, checkpoint_every=0, log_every=1, cache=str(workdir / "cache"),
                       encoder=args.encoder, threads=args.threads, seed=0)
    model = build_model(base)  # one model for all runs: construction is not what is measured
    train_data = None if data else SyntheticDataset(args.scenes * 20, model)

    def timed(name: str, use_cache: bool, run: int) -> tuple[list[float], float]:
        out = workdir / f"{name.replace(', ', '-').replace(' ', '-')}-{run}"
        cfg = TrainConfig(**{**base.to_dict(), "out": str(out), "use_cache": use_cache})
        t0 = time.perf_counter()
        Trainer(cfg, model=model, train_data=train_data, validate=False, progress=False).run()
        wall = time.perf_counter() - t0
        rows = list(csv.DictReader(open(out / "metrics.csv")))
        return [float(r["samples_per_s"]) for r in rows[1:] if r["samples_per_s"]], wall  # step 1: warm-up

    # An untimed warm-up (kernel selection, first-touch allocations), then the cold cache once; then
    # no cache and warm cache alternate, so slow spells of a shared machine hit both alike.
    Trainer(TrainConfig(**{**base.to_dict(), "out": str(workdir / "warm-up"), "steps": 2, "use_cache": False}),
            model=model, train_data=train_data, validate=False, progress=False).run()
    samples = {"no cache": ([], 0.0, 0), "cache, cold": ([], 0.0, 0), "cache, warm": ([], 0.0, 0)}
    plan = [("cache, cold", True)] + [("no cache", False), ("cache, warm", True)] * args.repeats
    for i, (name, use_cache) in enumerate(plan):
        per_step, wall = timed(name, use_cache, i)
        rates, walls, runs = samples[name]
        samples[name] = (rates + per_step, walls + wall, runs + 1)
        print(f"  run {i + 1}/{len(plan)} {name:<12} median {statistics.median(per_step):7.2f} samples/s", flush=True)
    return [(name, statistics.median(rates), runs * args.steps * args.batch_size / walls)
            for name, (rates, walls, runs) in samples.items()]


def compare_step(args, data: Path, workdir: Path) -> None:
    """Old (dense) beside new (sparse) training steps on the same batches; see the module docstring."""
    import torch

    from graspclip.data.dataset import GraspDataset, collate_grasp_batch
    from graspclip.models import GraspCLIP
    from graspclip.train.cache import FeatureCache

    model = GraspCLIP.from_pretrained(args.model) if args.model else GraspCLIP()
    model.train()
    cache = FeatureCache(model, workdir / "cache")
    size, msize = model.config.input_size, model.config.map_size
    datasets = {mode: GraspDataset(data, "scene", "train", image_size=size, map_size=msize, codec=model.codec,
                                   fit="letterbox", sparse_angle=(mode == "new")) for mode in ("old", "new")}
    order = torch.randperm(len(datasets["old"]), generator=torch.Generator().manual_seed(0)).tolist()
    batches = [order[i * args.batch_size:(i + 1) * args.batch_size] for i in range(args.steps)]
    optimizer = torch.optim.Adam(model.trainable_parameters(), lr=1e-4)
    params = [p for p in model.trainable_parameters()]
    for idx in batches[:2]:  # fill the feature cache (cold cost is not the step's)
        b = collate_grasp_batch([datasets["old"][i] for i in idx])
        cache.visual(b["image"]), cache.text(b["instruction"])
    times = {"old": [], "new": []}
    worst = 0.0
    for k, idx in enumerate(batches):
        # Both ways on the same weights, in alternating order; then one Adam step (timed once, added to both).
        grads = {}
        for mode in (("old", "new") if k % 2 == 0 else ("new", "old")):
            t0 = time.perf_counter()
            batch = collate_grasp_batch([datasets[mode][i] for i in idx])
            visual, text = cache.visual(batch["image"]), cache.text(batch["instruction"])
            targets = batch["maps"]
            pixels = targets["quality"][:, 0] > 0 if mode == "new" else None
            total, _ = model.loss(model.forward_features(visual, text, pixels), targets)
            optimizer.zero_grad(set_to_none=True)
            total.backward()
            times[mode].append(time.perf_counter() - t0)
            grads[mode] = (float(total.detach()), torch.cat([p.grad.flatten() for p in params if p.grad is not None]))
        t0 = time.perf_counter()
        optimizer.step()
        step = time.perf_counter() - t0
        times["old"][-1] += step
        times["new"][-1] += step
        (lo, go), (ln, gn) = grads["old"], grads["new"]
        worst = max(worst, abs(lo - ln) / max(abs(lo), 1e-12),
                    float((go - gn).abs().max() / go.abs().max().clamp(min=1e-12)))
    old, new = statistics.median(times["old"][1:]), statistics.median(times["new"][1:])
    print(f"\n| step (batch {args.batch_size}, cached features) | median s | samples/s |\n|---|---|---|")
    print(f"| old: dense angle targets, full angle map | {old:.3f} | {args.batch_size / old:.1f} |")
    print(f"| new: sparse targets, angle head at grasp pixels | {new:.3f} | {args.batch_size / new:.1f} |")
    print(f"speed-up {old / new:.2f}x over {len(batches)} alternating steps; largest relative difference of loss "
          f"or gradient between the two (same weights): {worst:.2e}")


def success_per_split(args, data: Path) -> None:
    from graspclip.data.splits import SPLITS
    from graspclip.evaluate import evaluate
    from graspclip.models import GraspCLIP
    from graspclip.train.cache import FeatureCache

    model = GraspCLIP.from_pretrained(args.eval_model)
    features = FeatureCache(model, args.cache) if args.cache else None
    print(f"\nsuccess of {args.eval_model or 'the shipped model'} on each split's test side ({data}):")
    for split in SPLITS:
        report = evaluate(model, data, split, features=features)
        print(f"  {split:<14} top-1 {report.success}   J@{report.top_k} {report.j_at_k}", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", help="an existing dataset directory (default: generate --scenes scenes)")
    p.add_argument("--scenes", type=int, default=24)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--batch-size", type=int, default=4)
    p.add_argument("--repeats", type=int, default=2, help="runs of each of no cache / warm cache (alternating)")
    p.add_argument("--threads", type=int, help="torch threads (default: torch's)")
    p.add_argument("--encoder", default="offline")
    p.add_argument("--eval-model", help="evaluate this saved model on every split instead of timing training")
    p.add_argument("--cache", help="feature cache for --eval-model")
    p.add_argument("--compare-step", action="store_true", help="old beside new training step (module docstring)")
    p.add_argument("--model", help="with --compare-step: a saved model to start from (default: a fresh cpu preset)")
    args = p.parse_args()
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    print(f"machine: {machine_info()}")
    with tempfile.TemporaryDirectory(prefix="bench-train-") as tmp:
        data, what = dataset_dir(args, Path(tmp))
        if args.compare_step:
            if data is None:
                sys.exit("--compare-step needs a dataset (--data, or scene generation)")
            compare_step(args, data, Path(tmp))
            return
        if args.eval_model:
            if data is None:
                sys.exit("--eval-model needs a dataset (--data, or scene generation)")
            success_per_split(args, data)
            return
        print(f"training throughput: cpu preset, {args.encoder} encoder, batch {args.batch_size}, {args.steps} steps, "
              f"{what}")
        rows = throughput(args, Path(tmp), data)
        base = rows[0][1]
        print("\n| features | samples/s (median step) | samples/s (overall) | vs no cache |\n|---|---|---|---|")
        for name, median, overall in rows:
            print(f"| {name} | {median:.2f} | {overall:.2f} | {median / base:.2f}x |")


if __name__ == "__main__":
    main()
