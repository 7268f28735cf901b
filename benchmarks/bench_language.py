"""Does the language change the grasp? The two probes of graspclip.language_probe on fresh scenes.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_language.py [--model DIR] [--cases 60] [--second-look]

With ``--second-look`` each probe runs twice on the same scenes, without and with the model's second look.
"""

import argparse
import os
import platform

os.environ.setdefault("MUJOCO_GL", "egl")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", default=None, help="model directory (default: the shipped model)")
    parser.add_argument("--cases", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--second-look", action="store_true", help="also with the model's second look")
    args = parser.parse_args()

    import torch

    from graspclip.language_probe import object_probe, part_probe
    from graspclip.metrics import success_rate
    from graspclip.models.graspclip import GraspCLIP
    from graspclip.models.second_look import SecondLook
    from graspclip.scenes import SceneConfig, SceneGenerator

    torch.set_num_threads(1)
    model = GraspCLIP.from_pretrained(args.model)
    gen = SceneGenerator(SceneConfig(image_size=320))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"model: {args.model or 'shipped'}; fresh scenes, seed {args.seed}")
    looks = {"": None}
    if args.second_look:
        looks[" with the second look"] = SecondLook.from_pretrained(args.model)
    for probe in (part_probe, object_probe):
        for label, look in looks.items():
            r = probe(model, gen, args.cases, seed=args.seed, look=look)
            rate = success_rate([True] * r.hits + [False] * (r.n - r.hits))
            print(f"{r.name:7s} probe{label}: {r.hits}/{r.n} = {rate}", flush=True)


if __name__ == "__main__":
    main()
