"""One run of a sweep, as a worker executes it: build, run, save, picture, export, report.

Everything a run leaves is in ``DIR/runs/<id>/``; ``result.json`` is written last, so a
run without it did not finish (and ``--resume`` runs it again).
"""

from __future__ import annotations

import json
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class RunSpec:
    """Everything a worker needs for one variant (plain data: it crosses processes)."""

    model: str
    variant: str
    params: dict[str, Any]
    out: str
    fixed: dict[str, str] = field(default_factory=dict)
    steps: int | None = None
    max_steps: int = 100_000
    time_limit: float = 600.0
    seed: int | None = None


def overrides_for(fixed: dict[str, str], params: dict[str, Any]) -> dict[str, str]:
    """The ``--set`` overrides that build a variant: the fixed ones and its parameters
    as text (floats exactly)."""
    return {**fixed, **{k: repr(v) if isinstance(v, float) else str(v)
                        for k, v in params.items()}}


def run_variant(spec: RunSpec) -> dict[str, Any]:
    """Run one variant; returns (and writes) its result record. Never raises."""
    from zora.apps.catalog import build_model
    from zora.core.errors import ModelDegenerate, SimulationDiverged, UnstableStep
    from zora.io import save
    from zora.io.atomic import write_text_atomic
    from zora.io.exporters import export
    from zora.sweep.previews import render

    folder = Path(spec.out) / "runs" / spec.variant
    folder.mkdir(parents=True, exist_ok=True)
    record: dict[str, Any] = {"id": spec.variant, "params": spec.params, "status": "failed",
                              "error": "", "metrics": {}, "wall_s": 0.0}
    start = time.perf_counter()
    try:
        _, model = build_model(spec.model, overrides_for(spec.fixed, spec.params),
                               seed=spec.seed)
        deadline = start + spec.time_limit
        result = model.run(steps=spec.steps, until_stable=spec.steps is None,
                           max_steps=spec.max_steps, stop=lambda: time.perf_counter() > deadline)
        timed_out = time.perf_counter() > deadline and (
            (spec.steps is None and not result.stable) or
            (spec.steps is not None and result.steps < spec.steps))
        save(model, folder / "state.xml")
        render(model, folder / "preview.png")
        export(model, "obj", folder / "model.obj")
        export(model, "threejs", folder / "model.json")
        metrics: dict[str, int | float] = {"stable": int(result.stable), "steps": result.steps}
        figures = model.metrics()
        for key, value in figures.items():
            if isinstance(value, bool):
                metrics[key] = int(value)
            elif isinstance(value, int | float):
                metrics[key] = value
        targets = model.targets()
        if targets:  # how many of the figures the model aims for this run reached
            metrics["targets_met"] = sum(t.met(figures) is True for t in targets)
            metrics["targets"] = len(targets)
        record.update(metrics=metrics, status="timeout" if timed_out else "done")
        if timed_out:
            record["error"] = f"time limit of {spec.time_limit} s reached"
    except SimulationDiverged as exc:
        record["error"] = f"diverged: {exc}"
    except ModelDegenerate as exc:
        record["error"] = f"degenerate: {exc}"
    except UnstableStep as exc:
        record["error"] = f"refused: {exc}"
    except Exception as exc:  # a failed run is recorded, never fatal to the sweep
        last = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
        where = f" ({Path(last.filename).name}:{last.lineno})" if last else ""
        record["error"] = f"{type(exc).__name__}: {exc}{where}"
    record["wall_s"] = time.perf_counter() - start
    write_text_atomic(folder / "result.json", json.dumps(record, indent=1))
    return record


def read_result(out: str | Path, variant: str) -> dict[str, Any] | None:
    """A finished run's record, or None if it did not finish."""
    path = Path(out) / "runs" / variant / "result.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


__all__ = ["RunSpec", "asdict", "overrides_for", "read_result", "run_variant"]
