"""`graspclip sim`: Run simulated robot grasping trials (Perception / Planning / Action)."""

from __future__ import annotations

import sys

NAME = "sim"
HELP = "Run simulated robot grasping trials (Perception / Planning / Action)."
DEFAULT_OUT = "results"
CHECKS_JSON, CHECKS_CSV = "grasp_checks.json", "grasp_checks.csv"


def configure(parser) -> None:
    parser.add_argument("--model", default="oracle",
                        help="'oracle' (ground-truth grasps), 'shipped' or a model directory (default: oracle)")
    parser.add_argument("--objects", type=int, default=1, help="objects per scene (default 1)")
    parser.add_argument("--clutter", choices=("light", "heavy"), default="light", help="clutter level (default light)")
    parser.add_argument("--all", action="store_true",
                        help="the paper's four settings: n1, n2, n4-light, n4-heavy (ignores --objects/--clutter)")
    parser.add_argument("--trials", type=int, default=20, help="trials per setting (default 20, as in the paper)")
    parser.add_argument("--seed", type=int, default=0, help="trial i of a setting uses seed S + i (default 0)")
    parser.add_argument("--image-size", type=int, default=320, help="camera image size in pixels (default 320)")
    parser.add_argument("--instances", default=None,
                        help="comma-separated instance ids to draw objects from (default: the whole library)")
    parser.add_argument("--checked-labels", action="store_true",
                        help="drop annotated grasps the simulated robot cannot execute (see --check-grasps) before "
                             "choosing targets and oracle grasps; results cached in OUT/grasp_checks.json")
    parser.add_argument("--check-grasps", action="store_true",
                        help="instead of trials: try every annotated grasp of each instance alone on the table and "
                             "print the ones the robot cannot lift (OUT/grasp_checks.csv)")
    parser.add_argument("--video", default=None, help="write a GIF of the chosen trials here")
    parser.add_argument("--video-trials", default="0",
                        help="comma-separated trial numbers (per setting) to record (default 0)")
    parser.add_argument("--out", default=DEFAULT_OUT, help=f"results directory (default {DEFAULT_OUT}/)")


def _instances(text: str | None) -> list[str] | None:
    from ..errors import GraspclipError
    from ..objects import get_instance

    if text is None:
        return None
    ids = [t.strip() for t in text.split(",") if t.strip()]
    if not ids:
        raise GraspclipError("--instances is empty")
    for i in ids:
        get_instance(i)  # a clear error for an unknown id
    return ids


def _check_grasps(args) -> int:
    import csv
    import io
    from pathlib import Path

    from ..objects import library
    from ..robot.labels import GraspLabelChecker
    from ..robot.files import write_public

    out = Path(args.out)
    ids = _instances(args.instances) or [inst.instance_id for inst in library()]
    checker = GraspLabelChecker(out / CHECKS_JSON)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["instance", "grasp", "part", "planned", "held", "on_part", "ok", "reason"])
    total = flagged = 0
    try:
        for iid in ids:
            checks = checker.check(iid)
            bad = [c for c in checks if not c.ok]
            total, flagged = total + len(checks), flagged + len(bad)
            for c in checks:
                w.writerow([iid, c.index, c.part, int(c.planned), int(c.held), int(c.on_part), int(c.ok), c.reason])
            print(f"{iid}: {len(checks) - len(bad)}/{len(checks)} grasps lift" +
                  "".join(f"\n  flagged #{c.index} ({c.part}): {c.reason}" for c in bad), flush=True)
    finally:
        checker.close()
    write_public(out / CHECKS_CSV, buf.getvalue().encode("utf-8"))
    print(f"{flagged} of {total} grasps flagged in {len(ids)} instances; wrote {out / CHECKS_CSV}")
    return 0


def run(args) -> int:
    from ..errors import GraspclipError

    if args.trials < 1:
        raise GraspclipError(f"--trials must be >= 1, got {args.trials}")
    if not 1 <= args.objects <= 6:
        raise GraspclipError(f"--objects must be 1..6, got {args.objects}")
    if args.image_size < 32:
        raise GraspclipError(f"--image-size must be >= 32 pixels, got {args.image_size}")
    if args.check_grasps:
        return _check_grasps(args)
    try:
        video_trials = {int(t) for t in args.video_trials.split(",") if t.strip()}
    except ValueError:
        raise GraspclipError(f"--video-trials must be comma-separated trial numbers, got {args.video_trials!r}") from None

    from pathlib import Path

    from ..robot.labels import GraspLabelChecker
    from ..robot.predictors import load_predictor
    from ..robot.report import format_markdown, summarize, write_report
    from ..robot.trial import SETTINGS, TrialRunner, setting_name
    from ..robot.video import TrialRecorder, save_gif

    settings = dict(SETTINGS) if args.all else {setting_name(args.objects, args.clutter): (args.objects, args.clutter)}
    predictor = load_predictor(args.model, seed=args.seed)
    checker = GraspLabelChecker(Path(args.out) / CHECKS_JSON) if args.checked_labels else None
    runner = TrialRunner(predictor, image_size=args.image_size, instances=_instances(args.instances),
                         label_filter=checker.filter_scene if checker else None)
    recorder = TrialRecorder(runner.generator) if args.video else None
    results = []
    try:
        for name, (n, clutter) in settings.items():
            for i in range(args.trials):
                record = recorder is not None and i in video_trials
                if record:
                    recorder.start(f"{name} #{i}")
                r = runner.run(args.seed + i, n, clutter, on_frame=recorder if record else None)
                r.setting = name
                if record:
                    recorder.finish(f"{name} #{i}: {'success' if r.success else 'failed at ' + str(r.failed_stage)}")
                results.append(r)
                status = "ok" if r.success else f"{r.failed_stage} failed: {r.reason}"
                print(f"[{name} {i + 1}/{args.trials}] {r.instruction!r} -> {status}", flush=True)
    finally:
        runner.close()
        if checker is not None:
            checker.close()
    labels = "physically checked labels (--checked-labels)" if checker else "all annotated labels"
    notes = [f"{args.trials} trials per setting, seeds {args.seed}..{args.seed + args.trials - 1}, "
             f"{args.image_size}-px camera, {labels}."]
    paths = write_report(args.out, results, getattr(predictor, "name", args.model), args.seed, notes)
    print()
    print(format_markdown(summarize(results), getattr(predictor, "name", args.model), args.seed, notes))
    print(f"wrote {paths['md']}, {paths['csv']} and {paths['trials']}")
    if recorder is not None:
        if recorder.frames:
            save_gif(recorder.frames, args.video)
            print(f"wrote {args.video} ({len(recorder.frames)} frames)")
        else:
            print("no trial recorded: --video-trials names no trial that ran", file=sys.stderr)
    return 0
