"""How many times each strip of quads crosses each line (the floor and the openings' sides).

A strip that crosses a line has its rungs along it there, so the chain that will follow
the line gets one edge per crossing: cutting a strip in two adds an edge to the chain of
every line it crosses. ``count_cost`` is what the lines' counts cost against their
lengths, the stops' ``row_cost`` summed: n edges over a line l edge lengths long cost
(n - l)^2 / n.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from zora.apps.quadmesher.stops import row_cost
from zora.physics.numerics import dot, norm

#: a strip crosses a line where its centre line meets it at more than 45 degrees
SLANT = math.sqrt(0.5)


def strip_crossings(centroids: list[np.ndarray], planes: list,
                    within_arc: Callable[[np.ndarray, int], np.ndarray]) -> np.ndarray:
    """(strips x planes) how many times each closed strip, given by its faces' centroids
    in order (m), crosses each plane's line: its centre line changes side of the plane
    between two faces, at more than 45 degrees to it, at a point ``within_arc(points,
    plane)`` (``Alignment.within_arc``: between an opening side's corners). The same
    bits on every CPU (``numerics.dot``)."""
    out = np.zeros((len(centroids), len(planes)), dtype=np.int64)
    for j, (_, point, normal, arc) in enumerate(planes):
        for k, f in enumerate(centroids):
            g = np.roll(f, -1, axis=0)
            s, t = dot(f - point, normal), dot(g - point, normal)
            # across the line, not along it: a strip that runs beside a line and wanders
            # over it gives the rows beside the line, not its chain's edges
            hit = ((s < 0) != (t < 0)) & (np.abs(s - t) > SLANT * norm(g - f))
            if arc is not None and hit.any():
                w = (s[hit] / (s[hit] - t[hit]))[:, None]
                hit = within_arc(f[hit] + w * (g[hit] - f[hit]), j)
            out[k, j] = int(np.count_nonzero(hit))
    return out


def count_cost(counts: np.ndarray, lengths: np.ndarray) -> float:
    """The lines' counts against their lengths (both in edges): ``stops.row_cost``
    summed, (n - l)^2 / n, a line no strip crosses counted as one edge."""
    return float(row_cost(np.maximum(counts, 1), lengths).sum())
