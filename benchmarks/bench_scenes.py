"""Scene synthesis throughput: scenes/s at a given image size for 1 and 2 worker processes.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_scenes.py --scenes 40 --size 320 --workers 1 2

Each worker process owns one SceneGenerator (one GL context) and renders a fixed, seeded list
of scenes: 1-6 random library instances, half light and half heavy clutter. Worker start-up
(imports, GL context, the object library) is timed separately from the scenes.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "egl")

_state: dict = {}


def _plan(n: int, seed: int) -> list[tuple[int, list[str], str]]:
    import numpy as np

    from graspclip.objects import library
    from graspclip.scenes import MAX_OBJECTS, MIN_OBJECTS

    ids = [inst.instance_id for inst in library()]
    rng = np.random.default_rng(seed)
    plan = []
    for k in range(n):
        count = int(rng.integers(MIN_OBJECTS, MAX_OBJECTS + 1))
        plan.append((seed * 100_000 + k, [str(i) for i in rng.choice(ids, count, replace=False)],
                     "light" if k % 2 == 0 else "heavy"))
    return plan


def _init(size: int) -> None:
    from graspclip.objects import library
    from graspclip.scenes import SceneConfig, SceneGenerator

    library()
    gen = SceneGenerator(SceneConfig(image_size=size))
    gen.generate(0, [library()[0].instance_id], "light")  # warm-up: GL context, caches
    _state["gen"] = gen


def _one(item: tuple[int, list[str], str]) -> tuple[int, int, float]:
    """(objects, valid grasps, CPU seconds of this process, renderer threads included)."""
    seed, ids, clutter = item
    cpu = time.process_time()
    scene = _state["gen"].generate(seed, ids, clutter)
    return len(scene.objects), sum(len(o.valid_grasps) for o in scene.objects), time.process_time() - cpu


def _gl_renderer() -> str:
    try:
        from mujoco import gl_context
        from OpenGL import GL

        ctx = gl_context.GLContext(16, 16)
        ctx.make_current()
        name = GL.glGetString(GL.GL_RENDERER).decode()
        ctx.free()
        return name
    except Exception as exc:  # informative only
        return f"unknown ({type(exc).__name__})"


def machine_info() -> str:
    import mujoco

    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",)
    return (f"python {platform.python_version()}, mujoco {mujoco.__version__}, MUJOCO_GL={os.environ['MUJOCO_GL']}, "
            f"GL renderer: {_gl_renderer()}\ncpu: {cpu}, {os.cpu_count()} logical cores "
            f"(affinity {len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else '?'}), "
            f"load average {', '.join(f'{v:.2f}' for v in load)}")


def run(workers: int, plan, size: int) -> tuple[float, float, int, float]:
    ctx = mp.get_context("spawn")
    t0 = time.perf_counter()
    with ctx.Pool(workers, initializer=_init, initargs=(size,)) as pool:
        pool.map(_one, plan[:workers], chunksize=1)  # every worker has started and warmed up
        t1 = time.perf_counter()
        results = pool.map(_one, plan, chunksize=1)
        t2 = time.perf_counter()
    return t1 - t0, t2 - t1, sum(r[1] for r in results), sum(r[2] for r in results) / len(results)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=40)
    ap.add_argument("--size", type=int, default=320)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(machine_info())
    plan = _plan(args.scenes, args.seed)
    print(f"{args.scenes} scenes at {args.size}x{args.size}, 1-6 objects, half light / half heavy clutter")
    for w in args.workers:
        startup, elapsed, grasps, cpu = run(w, plan, args.size)
        print(f"workers={w}: {args.scenes / elapsed:6.2f} scenes/s  ({elapsed:.2f} s for {args.scenes}; "
              f"{1000 * cpu:.0f} ms CPU per scene; start-up {startup:.2f} s; "
              f"{grasps / args.scenes:.1f} valid grasps per scene)")
    # Other processes on the machine take their share: the load average tells how contended it was.
    print(f"load average after: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
