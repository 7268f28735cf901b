"""The report's target checks (graspclip.benchmark.targets) on hand-made results."""

from __future__ import annotations

from graspclip.benchmark.report import Result
from graspclip.benchmark.targets import ablation_target, error_ratio_target, interval_target, target_lines

BASELINES = ("tag", "og+tag", "cliport-s")
HALF_WIDTH = 3.0  # of each made-up 95 % interval


def result(method: str, success: float, split: str = "scene", templates: str = "train",
           half_width: float = HALF_WIDTH) -> Result:
    return Result(method, split, templates, 300, success, success - half_width, success + half_width, success,
                  500, 1.0)


def results(**success: float) -> list[Result]:
    return [result(m.replace("_", "-").replace("og-tag", "og+tag"), v) for m, v in success.items()]


def test_error_ratio_target_needs_six_tenths_of_the_best_baselines_error():
    # best baseline 80 % (error 20): GraspCLIP needs error <= 12, i.e. >= 88 %
    met, line = error_ratio_target(results(graspclip=88.0, tag=40.0, og_tag=60.0, cliport_s=80.0), "scene", BASELINES)
    assert met is True and "cliport-s" in line and "at most 12.0 %" in line and "ratio 0.60" in line
    met, line = error_ratio_target(results(graspclip=87.5, tag=40.0, og_tag=60.0, cliport_s=80.0), "scene", BASELINES)
    assert met is False and "**missed**" in line
    # far above the best baseline at low rates is still far from the ratio (the current benchmark's case)
    met, _ = error_ratio_target(results(graspclip=11.7, tag=5.3, og_tag=9.3, cliport_s=11.3), "scene", BASELINES)
    assert met is False


def test_interval_target_needs_every_baselines_interval_below_graspclips():
    met, line = interval_target(results(graspclip=90.0, tag=40.0, og_tag=60.0, cliport_s=80.0), "scene", BASELINES)
    assert met is True and "highest: 83.0 %" in line
    # above every baseline in point estimates, but 84 +- 3 and 80 +- 3 overlap
    met, line = interval_target(results(graspclip=84.0, tag=40.0, og_tag=60.0, cliport_s=80.0), "scene", BASELINES)
    assert met is False and "cliport-s 80.0 %" in line and "og+tag" not in line
    # a baseline above GraspCLIP is named as such
    met, line = interval_target(results(graspclip=9.3, tag=4.0, og_tag=8.7, cliport_s=11.0), "scene", BASELINES)
    assert met is False and "cliport-s 11.0 % [8.0, 14.0] (not below GraspCLIP)" in line
    # narrower intervals separate the same point estimates
    narrow = [result(m, v, half_width=1.0) for m, v in (("graspclip", 84.0), ("tag", 40.0), ("og+tag", 60.0),
                                                          ("cliport-s", 80.0))]
    assert interval_target(narrow, "scene", BASELINES)[0] is True


def test_targets_report_missing_methods_instead_of_guessing():
    for check in (interval_target, error_ratio_target):
        met, line = check(results(graspclip=90.0, tag=40.0), "scene", BASELINES)
        assert met is None and "og+tag" in line and "cliport-s" in line
        # a result of another split does not count
        met, _ = check(results(graspclip=90.0, tag=40.0, og_tag=60.0) + [result("cliport-s", 1.0, "instance")],
                       "scene", BASELINES)
        assert met is None
        met, line = check(results(graspclip=90.0), "scene", ())  # --methods graspclip alone: nothing to beat
        assert met is None and "every baseline missing" in line


def test_ablation_order_full_above_fag_only_above_cog_only_fag_cog_below_both():
    met, line = ablation_target(results(graspclip=88.0, fag_only=80.0, cog_only=72.0, fag_cog=68.0), "scene")
    assert met is True and "intervals separate" in line
    met, line = ablation_target(results(graspclip=88.0, fag_only=77.0, cog_only=72.0, fag_cog=68.0), "scene")
    assert met is True and "intervals overlap" in line  # 77 +- 3 against 72 +- 3
    met, line = ablation_target(results(graspclip=88.0, fag_only=72.0, cog_only=77.0, fag_cog=68.0), "scene")
    assert met is False and line.index("cog-only") < line.index("fag-only")  # observed order, best first
    met, _ = ablation_target(results(graspclip=88.0, fag_only=77.0, cog_only=72.0, fag_cog=75.0), "scene")
    assert met is False  # fag-cog must be below both
    met, _ = ablation_target(results(graspclip=88.0, fag_only=77.0, cog_only=77.0, fag_cog=68.0), "scene")
    assert met is False  # a tie is not an order
    assert ablation_target(results(graspclip=88.0, fag_only=77.0), "scene")[0] is None


def test_target_lines_use_training_templates_only_and_say_which_are_missed():
    train = results(graspclip=90.0, tag=40.0, og_tag=60.0, cliport_s=80.0, fag_only=85.0, cog_only=86.0,
                    fag_cog=50.0)
    heldout = [result("cliport-s", 95.0, templates="heldout")]
    text = "\n".join(target_lines(train + heldout, ["scene", "instance"], BASELINES))
    sections = text.split("\n\n")
    assert "separated 95 % intervals" in sections[0] and "at most 0.6 of" in sections[4]
    assert "- scene: met" in sections[1] and "- instance: not measured" in sections[1]
    assert "- scene: **missed**" in sections[3]  # cog-only above fag-only
    assert "- scene: met" in sections[5]  # error 10 <= 0.6 x 20; the held-out 95 % is not counted
