"""graspclip.benchmark: the paper's perception tables (Table I baselines, Table III ablations).

    from graspclip.benchmark import BenchmarkConfig, run_benchmark
    paths = run_benchmark(BenchmarkConfig(data="data/main", out="results"))

trains every method's network on every split (through graspclip.train), evaluates each with
graspclip.evaluate on the split's test side (training and held-out templates), and writes
results/perception.{md,csv}, perception_heldout.csv, perception.png and qualitative.png. It resumes:
see :mod:`.runner`. ``graspclip benchmark`` is its command; docs/benchmark.md explains the budget.
"""

from .config import DEFAULT_EVAL_LIMIT, DEFAULT_STEPS, BenchmarkConfig
from .quick import quick_config
from .runner import Benchmark, run_benchmark

__all__ = ["Benchmark", "BenchmarkConfig", "DEFAULT_EVAL_LIMIT", "DEFAULT_STEPS", "quick_config", "run_benchmark"]
