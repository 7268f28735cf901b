"""Dataset generation throughput, end to end: `generate_dataset` scenes/s for 1 and 2 workers.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_generate.py --scenes 60 --image-size 320 --workers 1 2

Everything a user waits for is timed: planning, worker start-up (imports, GL context, object
library), rendering, PNG encoding and atomic writes, and the final assembly of annotations,
samples and manifest. Each run writes a fresh temporary directory. ``steady`` excludes the first
``--warmup`` scenes' wall time to show the rate once the workers are up.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")


def run_once(n_scenes: int, image_size: int, workers: int, seed: int) -> dict:
    from graspclip.data import format as fmt
    from graspclip.data.generate import GenerateConfig, generate_dataset

    tmp = Path(tempfile.mkdtemp(prefix="bench-generate-"))
    try:
        start = time.perf_counter()
        manifest = generate_dataset(tmp / "ds", GenerateConfig(n_scenes=n_scenes, seed=seed, image_size=image_size),
                                    workers=workers, progress=False)
        total = time.perf_counter() - start
        # Completion times of the scene directories give the rate after start-up.
        done = sorted(os.stat(fmt.scene_dir(tmp / "ds", k) / fmt.SCENE_META).st_mtime for k in range(n_scenes))
        size = sum(p.stat().st_size for p in (tmp / "ds").rglob("*") if p.is_file())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"workers": workers, "seconds": total, "scenes_per_s": n_scenes / total, "done_times": done,
            "samples": manifest["counts"]["samples"], "bytes": size}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=60)
    parser.add_argument("--image-size", type=int, default=320)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--warmup", type=int, default=4, help="scenes left out of the steady-state rate")
    args = parser.parse_args()

    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, MUJOCO_GL={os.environ['MUJOCO_GL']}")
    print(f"# {args.scenes} scenes at {args.image_size}x{args.image_size}, seed {args.seed}")
    print(f"{'workers':>7} {'seconds':>8} {'scenes/s':>9} {'steady/s':>9} {'samples':>8} {'MB':>6}")
    for w in args.workers:
        r = run_once(args.scenes, args.image_size, w, args.seed)
        t = r["done_times"]
        k = min(args.warmup, len(t) - 2)
        steady = (len(t) - 1 - k) / (t[-1] - t[k]) if len(t) > k + 1 and t[-1] > t[k] else float("nan")
        print(f"{w:>7} {r['seconds']:>8.2f} {r['scenes_per_s']:>9.2f} {steady:>9.2f} {r['samples']:>8} "
              f"{r['bytes'] / 1e6:>6.1f}")


if __name__ == "__main__":
    main()
