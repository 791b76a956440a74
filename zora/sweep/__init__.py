"""Design-space exploration: sweeps of a model's parameters on a local pool or a dask
cluster, into a folder Design Explorer opens as it is, with a gallery page."""

from zora.sweep.executors import DaskExecutor, Executor, LocalPool, executor_for
from zora.sweep.plan import Axis, SweepError, Variant, parse_vary, plan
from zora.sweep.sweep import Sweep, run_sweep

__all__ = ["Axis", "DaskExecutor", "Executor", "LocalPool", "Sweep", "SweepError", "Variant",
           "executor_for", "parse_vary", "plan", "run_sweep"]
