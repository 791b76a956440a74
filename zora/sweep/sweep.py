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
from zora.sweep.plan import Axis, SweepError, Variant, plan
from zora.sweep.runner import RunSpec, read_result, run_variant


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

    def variants(self) -> list[Variant]:
        return plan(self.axes, self.samples, self.seed)

    def _describe(self) -> dict[str, Any]:
        return {"model": self.model, "fixed": self.fixed, "steps": self.steps,
                "samples": self.samples, "seed": self.seed,
                "variants": [{"id": v.id, "params": v.params} for v in self.variants()]}

    def run(self, executor: Executor, resume: bool = False,
            progress: Callable[[dict[str, int]], None] | None = None) -> dict[str, dict]:
        """Run every variant not finished yet; returns the records by variant id."""
        self.out.mkdir(parents=True, exist_ok=True)
        meta = self.out / "sweep.json"
        described = self._describe()
        if meta.exists():
            if not resume:
                raise SweepError(f"{self.out}: holds a sweep already; give --resume "
                                 f"{self.out} to continue it, or another --out")
            if json.loads(meta.read_text()) != json.loads(json.dumps(described)):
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
