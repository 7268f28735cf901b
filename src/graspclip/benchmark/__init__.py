"""graspclip.benchmark: the paper's perception tables (Table I baselines, Table III ablations).

    from graspclip.benchmark import BenchmarkConfig, run_benchmark
    paths = run_benchmark(BenchmarkConfig(data="data/main", out="results"))

trains every method's network on every split (through graspclip.train), evaluates each with
graspclip.evaluate on the split's test side (training and held-out templates), and writes
results/perception.{md,csv}, perception_heldout.csv, perception.png and qualitative.png. Each finished
(method, split) leaves a committed record (:mod:`.records`), so the matrix resumes across sittings and
machines, and the report is rebuilt from the records alone (``report_from_records``): see :mod:`.runner`.
``graspclip benchmark`` is its command; docs/benchmark.md explains the budget.
"""

import importlib

_EXPORTS = {"Benchmark": "runner", "run_benchmark": "runner", "BenchmarkConfig": "config",
            "quick_config": "quick", "report_from_records": "report", "DEFAULT_STEPS": "defaults",
            "DEFAULT_EVAL_LIMIT": "defaults"}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    # Lazy, so that the command line reads .defaults without loading torch.
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'graspclip.benchmark' has no attribute {name!r}")
