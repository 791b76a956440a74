"""What a sweep runs: the variants of a model, from a grid or a Latin hypercube.

``--vary name=v1,v2,v3`` gives values; ``--vary name=start:stop:count`` an even range.
Without ``--samples`` the sweep is the full grid (every combination); with
``--samples K`` it is K Latin-hypercube samples of the ranges (list values are sampled
by index), reproducible from ``--seed``. A variant that comes out twice (a list axis with
fewer values than samples) is run once. A sweep of more than ``max_runs`` runs (a count
mistyped, 1000000 for 10) is refused before anything is built.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from zora.core.errors import ZoraError


class SweepError(ZoraError, ValueError):
    """A sweep that cannot be planned (bad --vary, no variants...)."""


#: the most runs a sweep plans unless told otherwise (``--max-runs``): at 3-20 s a
#: QuadMesher or Twister run, 10,000 are a day or two on two cores
MAX_RUNS = 10_000


@dataclass(frozen=True)
class Axis:
    """One varied parameter: its name and its values (numbers or text)."""

    name: str
    values: tuple[Any, ...]
    low: float | None = None  # a range, for Latin-hypercube sampling
    high: float | None = None


@dataclass(frozen=True)
class Variant:
    """One run of the sweep: its id and the parameter values it sets."""

    id: str
    params: dict[str, Any] = field(default_factory=dict)


def _number(text: str) -> Any:
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text and "e" not in text.lower() \
        else value


def parse_vary(spec: str) -> Axis:
    """``name=v1,v2`` or ``name=start:stop:count``."""
    name, sep, rest = spec.partition("=")
    name = name.strip()
    if not sep or not name or not rest:
        raise SweepError(f"--vary {spec!r}: expected name=v1,v2,... or name=start:stop:count")
    if ":" in rest and (rest.count(":") != 2 or "," in rest):
        raise SweepError(f"--vary {spec!r}: a range is start:stop:count")
    if rest.count(":") == 2:
        start, stop, count = rest.split(":")
        try:
            a, b, n = float(start), float(stop), int(count)
        except ValueError:
            raise SweepError(f"--vary {spec!r}: start and stop must be numbers and count an "
                             f"integer") from None
        if n < 1:
            raise SweepError(f"--vary {spec!r}: count must be at least 1")
        if n > 100 * MAX_RUNS:
            raise SweepError(f"--vary {spec!r}: {n:,} values; at most {100 * MAX_RUNS:,}")
        values = tuple(float(v) for v in np.linspace(a, b, n)) if n > 1 else (a,)
        return Axis(name, values, min(a, b), max(a, b))
    values = tuple(_number(v.strip()) for v in rest.split(",") if v.strip())
    if not values:
        raise SweepError(f"--vary {spec!r}: no values")
    numeric = all(isinstance(v, int | float) for v in values)
    return Axis(name, values, min(values) if numeric else None,
                max(values) if numeric else None)


def plan(axes: list[Axis], samples: int | None = None, seed: int = 0,
         max_runs: int = MAX_RUNS) -> list[Variant]:
    """The variants: the full grid of the axes, or ``samples`` Latin-hypercube points;
    more than ``max_runs`` of them is a ``SweepError``."""
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        raise SweepError("each parameter may be varied once")
    if not axes:
        raise SweepError("nothing to vary: give at least one --vary")
    count = math.prod(len(a.values) for a in axes) if samples is None else samples
    if count > max_runs:
        what = f" (--samples {samples:,})" if samples is not None else \
            f" ({' x '.join(f'{len(a.values):,}' for a in axes)})" if len(axes) > 1 else ""
        raise SweepError(f"{count:,} runs planned{what}, more than --max-runs "
                         f"{max_runs:,}: vary fewer values, sample (--samples K), or raise "
                         f"--max-runs")
    if samples is None:
        combos = list(itertools.product(*(a.values for a in axes)))
    else:
        from scipy.stats import qmc

        if samples < 1:
            raise SweepError("--samples must be at least 1")
        unit = qmc.LatinHypercube(d=len(axes), seed=seed).random(samples)
        combos = []
        for row in unit:
            combo = []
            for u, axis in zip(row, axes, strict=True):
                if axis.low is not None and len(axis.values) > 1 and \
                        all(isinstance(v, float) for v in axis.values):
                    combo.append(float(axis.low + u * (axis.high - axis.low)))
                else:
                    combo.append(axis.values[min(int(u * len(axis.values)),
                                                 len(axis.values) - 1)])
            combos.append(tuple(combo))
    # a list axis sampled by index gives the same value more than once: run each once
    combos = list(dict.fromkeys(combos))
    width = max(3, len(str(len(combos) - 1)))
    return [Variant(f"run-{k:0{width}d}", dict(zip(names, combo, strict=True)))
            for k, combo in enumerate(combos)]
