"""The issue's targets, checked on the recorded results, so the report says plainly which are met.

Per split, on instructions from training templates:

1. GraspCLIP above every baseline of Table I with separated 95 % intervals (its lower bound above
   each baseline's upper bound): at a few hundred test samples a point-estimate order can be noise.
2. The paper's ablation order: the full model above FAG-only above COG-only, FAG-COG below both
   (point estimates; the line says whether the intervals of the chain separate).
3. GraspCLIP's error rate at most ``ERROR_RATIO`` of the best baseline's (point estimates; the
   paper's own margin over CLIPort-S is 0.60 on the scene split).
"""

from __future__ import annotations

from typing import Protocol, Sequence

MAIN = "graspclip"
ERROR_RATIO = 0.6
ABLATION_ORDER = ("graspclip", "fag-only", "cog-only")  # best first, as in the paper's Table III
BELOW_BOTH = "fag-cog"  # below fag-only and cog-only
PERCENT = 100.0
MET, MISSED = "met", "**missed**"


class _Result(Protocol):  # report.Result; a protocol so this module needs nothing from the report
    method: str
    split: str
    templates: str
    success: float | None
    ci_low: float | None
    ci_high: float | None


def _separated(better: _Result, worse: _Result) -> bool:
    return better.ci_low > worse.ci_high


def _measured(results: Sequence[_Result], split: str, needed: Sequence[str]):
    """{method: result} on ``split``, and the line to print instead when some of ``needed`` is missing."""
    by_method = {r.method: r for r in results if r.split == split and r.success is not None}
    missing = [m for m in needed if m not in by_method] or ([] if len(needed) > 1 else ["every baseline"])
    return by_method, (f"{split}: not measured ({', '.join(missing)} missing)" if missing else None)


def interval_target(results: Sequence[_Result], split: str, baselines: Sequence[str]) -> tuple[bool | None, str]:
    """(met, one line) for target 1 on ``split``; met is None when a needed result is missing."""
    by_method, missing = _measured(results, split, (MAIN, *baselines))
    if missing:
        return None, missing
    main = by_method[MAIN]
    short = [by_method[m] for m in baselines if not _separated(main, by_method[m])]
    if not short:
        return True, (f"{split}: {MET}. GraspCLIP {main.success:.1f} % [{main.ci_low:.1f}, {main.ci_high:.1f}], its lower "
                      f"bound above every baseline's upper bound (highest: "
                      f"{max(by_method[m].ci_high for m in baselines):.1f} %)")
    words = ", ".join(f"{r.method} {r.success:.1f} % [{r.ci_low:.1f}, {r.ci_high:.1f}]"
                      + ("" if r.success < main.success else " (not below GraspCLIP)") for r in short)
    return False, (f"{split}: {MISSED}. GraspCLIP {main.success:.1f} % [{main.ci_low:.1f}, {main.ci_high:.1f}]; "
                   f"intervals not separated from: {words}")


def error_ratio_target(results: Sequence[_Result], split: str, baselines: Sequence[str]) -> tuple[bool | None, str]:
    """(met, one line) for target 3 on ``split``."""
    by_method, missing = _measured(results, split, (MAIN, *baselines))
    if missing:
        return None, missing
    main = by_method[MAIN]
    best = max((by_method[m] for m in baselines), key=lambda r: r.success)
    error, best_error = PERCENT - main.success, PERCENT - best.success
    met = error <= ERROR_RATIO * best_error
    return met, (f"{split}: {MET if met else MISSED}. GraspCLIP's error {error:.1f} % against the best baseline's, "
                 f"{best.method} at {best.success:.1f} % (error {best_error:.1f} %; the target is an error of at most "
                 f"{ERROR_RATIO * best_error:.1f} %, ratio {error / best_error if best_error else float('inf'):.2f})")


def ablation_target(results: Sequence[_Result], split: str) -> tuple[bool | None, str]:
    """(met, one line) for target 2 on ``split``."""
    needed = (*ABLATION_ORDER, BELOW_BOTH)
    by_method, missing = _measured(results, split, needed)
    if missing:
        return None, missing
    chain = [by_method[m] for m in ABLATION_ORDER]
    ordered = all(a.success > b.success for a, b in zip(chain, chain[1:]))
    below = all(by_method[BELOW_BOTH].success < by_method[m].success for m in ABLATION_ORDER[1:])
    met = ordered and below
    observed = ", ".join(f"{r.method} {r.success:.1f}" for r in
                         sorted((by_method[m] for m in needed), key=lambda r: -r.success))
    separated = all(_separated(a, b) for a, b in zip(chain, chain[1:]))
    return met, (f"{split}: {MET if met else MISSED}. Observed, best first: {observed} %"
                 + ("" if not met else f"; {'intervals separate' if separated else 'intervals overlap'}"))


def target_lines(results: Sequence[_Result], splits: Sequence[str], baselines: Sequence[str]) -> list[str]:
    """The report's "Targets" section body (training-template results)."""
    train = [r for r in results if r.templates == "train"]
    lines = ["1. GraspCLIP above every baseline with separated 95 % intervals:", ""]
    lines += [f"- {interval_target(train, s, baselines)[1]}" for s in splits]
    lines += ["", f"2. The paper's ablation order, {' > '.join(ABLATION_ORDER)}, with {BELOW_BOTH} below "
              f"{' and '.join(ABLATION_ORDER[1:])} (point estimates):", ""]
    lines += [f"- {ablation_target(train, s)[1]}" for s in splits]
    lines += ["", f"3. GraspCLIP's error rate at most {ERROR_RATIO:g} of the best baseline's (point estimates):", ""]
    lines += [f"- {error_ratio_target(train, s, baselines)[1]}" for s in splits]
    return lines
