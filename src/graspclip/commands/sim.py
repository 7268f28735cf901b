"""`graspclip sim`: Run simulated robot grasping trials (Perception / Planning / Action)."""

from __future__ import annotations

import sys

NAME = "sim"
HELP = "Run simulated robot grasping trials (Perception / Planning / Action)."
DEFAULT_OUT = "results"
CHECKS_JSON, CHECKS_CSV = "grasp_checks.json", "grasp_checks.csv"
MEDIA_DIR = "sim_media"  # under OUT: one success and one failure animation per setting
MEDIA_MAX_SIDE_PX, MEDIA_STRIDE = 160, 2  # small animations: a report shows eight of them


def configure(parser) -> None:
    parser.add_argument("--model", default="oracle",
                        help="'oracle' (ground-truth grasps), 'shipped' or a model directory (default: oracle)")
    parser.add_argument("--second-look", dest="second_look", action="store_true",
                        help="rerank the model's top candidates by its second look (graspclip second-look)")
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
    parser.add_argument("--top-k", dest="top_k", type=int, default=None,
                        help="grasps the robot-stack protocol may fall back to (default 5; the strict protocol "
                             "always uses the first)")
    parser.add_argument("--no-second-try", action="store_true",
                        help="skip the second try after a lift that comes up empty")
    parser.add_argument("--no-media", action="store_true",
                        help=f"do not rerun one success and one failure per setting as animations (OUT/{MEDIA_DIR}/)")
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
    from ..robot.label_checks import GraspLabelChecker
    from ..fileio import write_bytes_atomic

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
    write_bytes_atomic(out / CHECKS_CSV, buf.getvalue().encode("utf-8"))
    print(f"{flagged} of {total} grasps flagged in {len(ids)} instances; wrote {out / CHECKS_CSV}")
    return 0


def _command(args) -> str:
    """The command line that reproduces this run's results."""
    import shlex

    parts = ["graspclip", "sim", "--model", args.model]
    parts += ["--all"] if args.all else ["--objects", str(args.objects), "--clutter", args.clutter]
    parts += ["--trials", str(args.trials), "--seed", str(args.seed)]
    for flag, value, default in (("--image-size", args.image_size, 320), ("--top-k", args.top_k, None),
                                 ("--instances", args.instances, None)):
        if value != default:
            parts += [flag, str(value)]
    parts += [flag for flag, on in (("--second-look", args.second_look), ("--checked-labels", args.checked_labels),
                                    ("--no-second-try", args.no_second_try), ("--no-media", args.no_media)) if on]
    parts += ["--out", str(args.out)]
    return " ".join(shlex.quote(p) for p in parts)


def _code_version() -> str:
    """The code that ran: graspclip's version and, in a git checkout, its commit and whether files
    under src/ had uncommitted changes (the model's decoding may be among them)."""
    import subprocess
    from pathlib import Path

    from .. import __version__

    root = Path(__file__).resolve().parents[3]
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "src"], capture_output=True,
                               text=True, check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        return f"graspclip {__version__}"
    changed = f", with uncommitted changes in {len(dirty)} files under src/" if dirty else ""
    return f"graspclip {__version__} at commit {commit}{changed}"


def _status(r) -> str:
    def one(o) -> str:
        if o is None:
            return "-"
        where = (f" (grasp {o.rank}{', searched' if o.searched else ''}{', moved' if o.moved else ''})"
                 if o.rank > 1 or o.searched else "")
        return f"ok{where}" if o.success else f"{o.failed_stage} failed: {o.reason}"

    text = f"strict {one(r.strict)}"
    if r.stack is not None and (r.stack.success != r.strict.success or r.stack.rank > 1 or r.stack.searched):
        text += f" | stack {one(r.stack)}"
    if r.retry is not None:
        text += f" | 2nd try {one(r.retry)}"
    return text


def _pick_media(results) -> list[tuple[str, str, object]]:
    """(setting, "success" | "failure", trial) to animate: per setting the first strict success (else
    the first robot-stack one) and the first trial failing in the robot stack for its setting's most
    common cause (else the first strict failure)."""
    from collections import Counter

    picks = []
    by: dict[str, list] = {}
    for r in results:
        by.setdefault(r.setting, []).append(r)
    for setting, rs in by.items():
        success = next((r for r in rs if r.success), None) or next((r for r in rs if r.retry_success), None)
        failed = [r for r in rs if not r.retry_success]
        if failed:
            common = Counter((r.stack.failed_stage, r.stack.cause) for r in failed).most_common(1)[0][0]
            failure = next(r for r in failed if (r.stack.failed_stage, r.stack.cause) == common)
        else:
            failure = next((r for r in rs if not r.success), None)
        picks += [(setting, kind, r) for kind, r in (("success", success), ("failure", failure)) if r is not None]
    return picks


def _caption(r) -> str:
    def one(o) -> str:
        return "success" if o.success else f"{o.failed_stage}: {o.cause}"

    text = f"seed {r.seed}, \"{r.instruction}\": strict {one(r.strict)}"
    if r.stack is not None:
        text += f"; robot stack {one(r.stack)}"
    if r.retry is not None:
        text += f"; second try {one(r.retry)}"
    return text


def _record_media(runner, results, settings, out) -> dict[str, list[tuple[str, str]]]:
    """Rerun the picked trials with a recorder (a trial is deterministic: same seed, same outcome)
    and write their animations; setting -> [(caption, path relative to ``out``)]."""
    from ..robot.video import TrialRecorder, save_gif

    recorder = TrialRecorder(runner.generator, max_side_px=MEDIA_MAX_SIDE_PX, stride=MEDIA_STRIDE)
    media: dict[str, list[tuple[str, str]]] = {}
    for setting, kind, r in _pick_media(results):
        n, clutter = settings[setting]
        recorder.frames = []
        recorder.start(f"{setting} s{r.seed}")
        again = runner.run(r.seed, n, clutter, on_frame=recorder)
        same = all(getattr(again, p) == getattr(r, p) for p in ("strict", "stack", "retry"))
        recorder.finish(f"{setting} s{r.seed}: {'ok' if r.retry_success else 'failed'}")
        rel = f"{MEDIA_DIR}/{setting}-{kind}.gif"
        save_gif(recorder.frames, out / rel, recorder.frame_period_s)
        caption = f"{kind}, {_caption(r)}" + ("" if same else " (the recorded rerun came out differently)")
        media.setdefault(setting, []).append((caption, rel))
        print(f"wrote {out / rel} ({len(recorder.frames)} frames)", flush=True)
    return media


def run(args) -> int:
    from ..errors import GraspclipError

    if args.trials < 1:
        raise GraspclipError(f"--trials must be >= 1, got {args.trials}")
    if not 1 <= args.objects <= 6:
        raise GraspclipError(f"--objects must be 1..6, got {args.objects}")
    if args.image_size < 32:
        raise GraspclipError(f"--image-size must be >= 32 pixels, got {args.image_size}")
    if args.top_k is not None and args.top_k < 1:
        raise GraspclipError(f"--top-k must be >= 1, got {args.top_k}")
    if args.check_grasps:
        return _check_grasps(args)
    try:
        video_trials = {int(t) for t in args.video_trials.split(",") if t.strip()}
    except ValueError:
        raise GraspclipError(f"--video-trials must be comma-separated trial numbers, got {args.video_trials!r}") from None

    from pathlib import Path

    from ..robot.label_checks import GraspLabelChecker
    from ..robot.predictors import load_predictor
    from ..robot.report import format_markdown, summarize, write_report
    from ..robot.search import DEFAULT_TOP_K
    from ..robot.trial import SETTINGS, TrialRunner, setting_name
    from ..robot.video import TrialRecorder, save_gif

    settings = dict(SETTINGS) if args.all else {setting_name(args.objects, args.clutter): (args.objects, args.clutter)}
    code = _code_version()  # the code that runs, read before a long run in which the checkout may change
    predictor = load_predictor(args.model, seed=args.seed, second_look=args.second_look)
    checker = GraspLabelChecker(Path(args.out) / CHECKS_JSON) if args.checked_labels else None
    top_k = DEFAULT_TOP_K if args.top_k is None else args.top_k
    runner = TrialRunner(predictor, image_size=args.image_size, top_k=top_k, instances=_instances(args.instances),
                         label_filter=checker.filter_scene if checker else None, second_try=not args.no_second_try)
    recorder = TrialRecorder(runner.generator) if args.video else None
    results = []
    media = None
    try:
        for name, (n, clutter) in settings.items():
            for i in range(args.trials):
                record = recorder is not None and i in video_trials
                if record:
                    recorder.start(f"{name} #{i}")
                r = runner.run(args.seed + i, n, clutter, on_frame=recorder if record else None)
                r.setting = name
                if record:
                    outcome = "success" if r.success else f"failed at {r.strict.failed_stage}"
                    recorder.finish(f"{name} #{i}: {outcome}")
                results.append(r)
                print(f"[{name} {i + 1}/{args.trials}] {r.instruction!r} -> {_status(r)} ({r.wall_s:.1f} s)",
                      flush=True)
        if not args.no_media:
            media = _record_media(runner, results, settings, Path(args.out))
    finally:
        runner.close()
        if checker is not None:
            checker.close()
    labels = "physically checked labels (--checked-labels)" if checker else "all annotated labels"
    retry = ("no second try (--no-second-try)" if args.no_second_try else
             "no second try for the oracle (its labels describe the first layout only)" if not runner.second_try else
             "a second try after an empty lift")
    notes = [f"{args.trials} trials per setting, seeds {args.seed}..{args.seed + args.trials - 1} (trial i of every "
             f"setting uses seed {args.seed} + i), {args.image_size}-px camera, {labels}; robot stack with the "
             f"top {top_k} grasps, {retry}.",
             "Trial times are wall-clock seconds on the machine that ran this, every protocol of a trial together "
             "(prediction, planning, search and physics).",
             f"Code: {code}."]
    name = getattr(predictor, "name", args.model)
    paths = write_report(args.out, results, name, args.seed, notes, media, _command(args))
    print()
    print(format_markdown(summarize(results), name, args.seed, notes, results))
    print(f"wrote {paths['md']}, {paths['csv']} and {paths['trials']}")
    if recorder is not None:
        if recorder.frames:
            save_gif(recorder.frames, args.video)
            print(f"wrote {args.video} ({len(recorder.frames)} frames)")
        else:
            print("no trial recorded: --video-trials names no trial that ran", file=sys.stderr)
    return 0
