"""The report's target checks (graspclip.benchmark.targets) on hand-made results."""

from __future__ import annotations

from graspclip.benchmark.report import Result
from graspclip.benchmark.targets import ablation_target, baseline_target, target_lines

BASELINES = ("tag", "og+tag", "cliport-s")
HALF_WIDTH = 3.0  # of each made-up 95 % interval


def result(method: str, success: float, split: str = "scene", templates: str = "train") -> Result:
    return Result(method, split, templates, 300, success, success - HALF_WIDTH, success + HALF_WIDTH, success,
                  500, 1.0)


def results(**success: float) -> list[Result]:
    return [result(m.replace("_", "-").replace("og-tag", "og+tag"), v) for m, v in success.items()]


def test_baseline_target_needs_half_the_best_baselines_error():
    # best baseline 80 % (error 20): GraspCLIP needs error <= 10, i.e. >= 90 %
    met, line = baseline_target(results(graspclip=90.0, tag=40.0, og_tag=60.0, cliport_s=80.0), "scene", BASELINES)
    assert met is True and "cliport-s" in line and "intervals separate" in line
    met, line = baseline_target(results(graspclip=89.0, tag=40.0, og_tag=60.0, cliport_s=80.0), "scene", BASELINES)
    assert met is False and "**missed**" in line
    # above the best baseline is not enough, and below it says so
    met, line = baseline_target(results(graspclip=11.7, tag=5.3, og_tag=9.3, cliport_s=11.3), "scene", BASELINES)
    assert met is False and "intervals overlap" in line
    met, line = baseline_target(results(graspclip=9.3, tag=4.0, og_tag=8.7, cliport_s=11.0), "scene", BASELINES)
    assert met is False and "not above" in line


def test_baseline_target_reports_missing_methods_instead_of_guessing():
    met, line = baseline_target(results(graspclip=90.0, tag=40.0), "scene", BASELINES)
    assert met is None and "og+tag" in line and "cliport-s" in line
    # a result of another split does not count
    met, _ = baseline_target(results(graspclip=90.0, tag=40.0, og_tag=60.0) + [result("cliport-s", 1.0, "instance")],
                             "scene", BASELINES)
    assert met is None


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


def test_target_lines_use_training_templates_only():
    train = results(graspclip=90.0, tag=40.0, og_tag=60.0, cliport_s=80.0)
    heldout = [result("cliport-s", 95.0, templates="heldout")]
    text = "\n".join(target_lines(train + heldout, ["scene", "instance"], BASELINES))
    assert "- scene: met" in text and "- instance: not measured" in text
