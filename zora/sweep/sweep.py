"""Running a sweep: plan the variants, skip the finished ones, run the rest on an
executor, and keep results.csv, status.csv and index.html up to date as runs arrive."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zora.io.atomic import write_text_atomic
from zora.sweep.executors import Executor, executor_for
from zora.sweep.outputs import write_gallery, write_results
from zora.sweep.plan import MAX_RUNS, Axis, SweepError, Variant, plan
from zora.sweep.runner import RunSpec, overrides_for, read_result, run_variant


@dataclass
class Sweep:
    """A sweep of ``model`` over ``axes`` into the folder ``out``."""

    model: str
    axes: list[Axis]
    out: Path
    samples: int | None = None
    seed: int = 0
    fixed: dict[str, str] = field(default_factory=dict)
    steps: int | None = None
    max_steps: int = 100_000
    time_limit: float = 600.0
    max_runs: int = MAX_RUNS  # more planned runs are refused (not part of the plan)

    def variants(self) -> list[Variant]:
        """The planned variants (planned once: the sweep's fields do not change)."""
        if self.__dict__.get("_variants") is None:
            self._variants = plan(self.axes, self.samples, self.seed, self.max_runs)
        return self._variants

    def _describe(self) -> dict[str, Any]:
        return {"model": self.model, "fixed": self.fixed, "steps": self.steps,
                "samples": self.samples, "seed": self.seed,
                "max_steps": self.max_steps, "time_limit": self.time_limit,
                "axes": [{"name": a.name, "values": list(a.values), "low": a.low,
                          "high": a.high} for a in self.axes],
                "variants": [{"id": v.id, "params": v.params} for v in self.variants()]}

    @classmethod
    def from_folder(cls, out: Path) -> Sweep:
        """The sweep whose plan ``out/sweep.json`` holds (to resume it as it was planned)."""
        meta = Path(out) / "sweep.json"
        if not meta.is_file():
            raise SweepError(f"{out}: holds no sweep (no sweep.json) to resume")
        try:
            plan_ = json.loads(meta.read_text())
            axes = [Axis(a["name"], tuple(a["values"]), a["low"], a["high"])
                    for a in plan_["axes"]]
            return cls(plan_["model"], axes, Path(out), plan_["samples"], plan_["seed"],
                       dict(plan_["fixed"]), plan_["steps"], plan_["max_steps"],
                       plan_["time_limit"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SweepError(f"{meta}: not a sweep plan this version can resume "
                             f"({type(exc).__name__}: {exc}); give the --vary options "
                             f"again") from None

    def check(self, limit: int = 100) -> None:
        """Build (without running) every variant, or with more than ``limit`` of them each
        value of each axis once, so a bad name or value fails before the first run, with
        nothing written (``SweepError`` naming the parameter and value)."""
        from zora.apps.catalog import build_model

        variants = self.variants()  # plan() refuses a sweep with nothing to vary
        first = variants[0].params
        if len(variants) <= limit:
            trials = [v.params for v in variants]
        else:
            trials = [{**first, a.name: value} for a in self.axes for value in a.values]
        for params in trials:
            try:
                build_model(self.model, overrides_for(self.fixed, params), seed=self.seed)
            except Exception as exc:
                values = ", ".join(f"{k}={v}" for k, v in params.items())
                raise SweepError(f"the variant {values} cannot be built: {exc}") from None

    def run(self, executor: Executor, resume: bool = False,
            progress: Callable[[dict[str, int]], None] | None = None) -> dict[str, dict]:
        """Run every variant not finished yet; returns the records by variant id."""
        if self.out.exists() and not self.out.is_dir():
            raise SweepError(f"{self.out}: is a file, not a folder for the sweep's runs")
        self.out.mkdir(parents=True, exist_ok=True)
        meta = self.out / "sweep.json"
        described = self._describe()
        if meta.exists():
            if not resume:
                raise SweepError(f"{self.out}: holds a sweep already; give --resume "
                                 f"{self.out} to continue it, or another --out")
            before = json.loads(meta.read_text())
            now = json.loads(json.dumps(described))
            if {k: v for k, v in before.items() if k in now} != \
                    {k: v for k, v in now.items() if k in before}:
                raise SweepError(f"{self.out}: --resume needs the same model, parameters and "
                                 f"variants as the sweep that made it")
        write_text_atomic(meta, json.dumps(described, indent=1))
        variants = self.variants()
        records: dict[str, dict] = {}
        for v in variants:
            rec = read_result(self.out, v.id) if resume else None
            if rec is not None and rec.get("status") == "done":
                records[v.id] = rec
        todo = [v for v in variants if v.id not in records]
        counts = {"total": len(variants), "done": len(records), "failed": 0,
                  "running": min(executor.workers, len(todo))}
        self._write(variants, records)
        if progress:
            progress(counts)
        specs = [RunSpec(self.model, v.id, v.params, str(self.out), self.fixed, self.steps,
                         self.max_steps, self.time_limit, self.seed) for v in todo]
        left = len(specs)
        for rec in executor.map_unordered(run_variant, specs):
            records[rec["id"]] = rec
            left -= 1
            counts["done" if rec["status"] == "done" else "failed"] += 1
            counts["running"] = min(executor.workers, left)
            self._write(variants, records)
            if progress:
                progress(counts)
        return records

    def _write(self, variants: list[Variant], records: dict[str, dict]) -> None:
        write_results(self.out, variants, records)
        write_gallery(self.out, self.model, variants, records)


def run_sweep(sweep: Sweep, workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, show_progress: bool | None = None) -> dict[str, dict]:
    """Run ``sweep`` on a local pool (or a dask cluster), with a progress bar on a terminal."""
    executor = executor_for(workers, scheduler)
    bar = None
    if show_progress if show_progress is not None else sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(sweep.variants()), unit="run", file=sys.stderr, leave=False)

    def progress(counts: dict[str, int]) -> None:
        if bar is not None:
            bar.n = counts["done"] + counts["failed"]
            bar.set_postfix(done=counts["done"], failed=counts["failed"],
                            running=counts["running"])
            bar.refresh()

    try:
        return sweep.run(executor, resume=resume, progress=progress)
    finally:
        if bar is not None:
            bar.close()
        executor.close()
