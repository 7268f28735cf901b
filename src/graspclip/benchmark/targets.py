"""The issue's targets, checked on the stored results, so the report says plainly which are met.

1. GraspCLIP beats every baseline of Table I on each split, with its error rate at most
   ``ERROR_RATIO`` of the best baseline's (the paper's own margin over CLIPort-S is 0.60 on the
   scene split).
2. The paper's ablation order: the full model above FAG-only above COG-only, FAG-COG below both.

Point estimates decide "met"; each line also says whether the 95 % intervals separate, because at
a few hundred test samples a point-estimate order can be noise.
"""

from __future__ import annotations

from typing import Protocol, Sequence

MAIN = "graspclip"
ERROR_RATIO = 0.5
ABLATION_ORDER = ("graspclip", "fag-only", "cog-only")  # best first, as in the paper's Table III
BELOW_BOTH = "fag-cog"  # below fag-only and cog-only
PERCENT = 100.0


class _Result(Protocol):  # report.Result; a protocol so this module needs nothing from the report
    method: str
    split: str
    templates: str
    success: float | None
    ci_low: float | None
    ci_high: float | None


def _separated(better: _Result, worse: _Result) -> bool:
    return better.ci_low > worse.ci_high


def _interval_word(better: _Result, worse: _Result) -> str:
    return "intervals separate" if _separated(better, worse) else "intervals overlap"


def baseline_target(results: Sequence[_Result], split: str, baselines: Sequence[str]) -> tuple[bool | None, str]:
    """(met, one line) for target 1 on ``split``; met is None when a needed result is missing."""
    by_method = {r.method: r for r in results if r.split == split and r.success is not None}
    main, others = by_method.get(MAIN), [by_method[m] for m in baselines if m in by_method]
    if main is None or len(others) < len(baselines):
        missing = [m for m in (MAIN, *baselines) if m not in by_method]
        return None, f"{split}: not measured ({', '.join(missing)} missing)"
    best = max(others, key=lambda r: r.success)
    error, best_error = PERCENT - main.success, PERCENT - best.success
    met = main.success > best.success and error <= ERROR_RATIO * best_error
    return met, (f"{split}: {'met' if met else '**missed**'}. GraspCLIP {main.success:.1f} % (error {error:.1f} %) "
                 f"against the best baseline, {best.method}, {best.success:.1f} % (error {best_error:.1f} %; "
                 f"the target is an error of at most {ERROR_RATIO * best_error:.1f} %); "
                 f"{_interval_word(main, best) if main.success > best.success else 'GraspCLIP is not above it'}")


def ablation_target(results: Sequence[_Result], split: str) -> tuple[bool | None, str]:
    """(met, one line) for target 2 on ``split``."""
    by_method = {r.method: r for r in results if r.split == split and r.success is not None}
    needed = (*ABLATION_ORDER, BELOW_BOTH)
    if any(m not in by_method for m in needed):
        return None, f"{split}: not measured ({', '.join(m for m in needed if m not in by_method)} missing)"
    chain = [by_method[m] for m in ABLATION_ORDER]
    ordered = all(a.success > b.success for a, b in zip(chain, chain[1:]))
    below = all(by_method[BELOW_BOTH].success < by_method[m].success for m in ABLATION_ORDER[1:])
    met = ordered and below
    observed = ", ".join(f"{r.method} {r.success:.1f}" for r in
                         sorted((by_method[m] for m in needed), key=lambda r: -r.success))
    separated = all(_separated(a, b) for a, b in zip(chain, chain[1:]))
    return met, (f"{split}: {'met' if met else '**missed**'}. Observed, best first: {observed} %"
                 + ("" if not met else f"; {'intervals separate' if separated else 'intervals overlap'}"))


def target_lines(results: Sequence[_Result], splits: Sequence[str], baselines: Sequence[str]) -> list[str]:
    """The report's "Targets" section body (training-template results)."""
    train = [r for r in results if r.templates == "train"]
    lines = [f"GraspCLIP above every baseline with at most {ERROR_RATIO:g} of the best baseline's error rate "
             "(point estimates):", ""]
    lines += [f"- {baseline_target(train, s, baselines)[1]}" for s in splits]
    lines += ["", f"The paper's ablation order, {' > '.join(ABLATION_ORDER)}, with {BELOW_BOTH} below "
              f"{' and '.join(ABLATION_ORDER[1:])}:", ""]
    lines += [f"- {ablation_target(train, s)[1]}" for s in splits]
    return lines
