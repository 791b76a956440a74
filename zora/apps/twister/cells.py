"""Each column's cell of the slab, summed from the slab samples (a numba kernel).

A sample belongs to the cell of the column top nearest to it. Of each cell the swarm
needs its size and centre, the samples no bearing circle covers (its bare slab and the
centre of that), the samples only its own circle covers (its sole load), and the samples
no neighbour could reach (its loss, were the column removed). The sums run over the
samples in order, one at a time, so they are the same bits as numpy's ``bincount``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from zora.apps.twister.nearest import k_nearest

NEIGHBOURS = 8  # the nearest tops looked at for each sample (its own and seven more)


@dataclass(frozen=True)
class CellSums:
    """Per column, in samples (multiply by the sample's area for m^2) and metres."""

    size: np.ndarray  # samples in the cell
    centre: np.ndarray  # (M, 2) the cell's centre (m); nan for an empty cell
    bare: np.ndarray  # samples of the cell no circle covers
    hole: np.ndarray  # (M, 2) the centre of those (m); nan where there are none
    sole: np.ndarray  # samples only the column's own circle covers
    loss: np.ndarray  # samples no neighbour could reach
    bare_total: int  # samples of the whole slab no circle covers
    needed: np.ndarray  # the farthest sample only the column's own circle covers (m; 0: none)


@njit(cache=True)
def _sums(samples, tops, dist, idx, radius, reach0, slack):  # pragma: no cover
    n, k = dist.shape
    m = tops.shape[0]
    size = np.zeros(m, dtype=np.int64)
    bare = np.zeros(m, dtype=np.int64)
    sole = np.zeros(m, dtype=np.int64)
    loss = np.zeros(m, dtype=np.int64)
    sums = np.zeros((m, 4))  # x, y of the cell; x, y of its bare samples
    needed = np.zeros(m)  # the farthest sample only this column covers (m)
    bare_total = 0
    for p in range(n):
        owner = idx[p, 0]
        carriers = 0
        first = -1
        for j in range(k):
            i = idx[p, j]
            if i < m and dist[p, j] <= radius[i]:
                carriers += 1
                if first < 0:
                    first = i
        own = dist[p, 0] <= radius[owner]
        size[owner] += 1
        sums[owner, 0] += samples[p, 0]
        sums[owner, 1] += samples[p, 1]
        if carriers == 0:
            bare[owner] += 1
            bare_total += 1
            sums[owner, 2] += samples[p, 0]
            sums[owner, 3] += samples[p, 1]
        elif carriers == 1:
            if own:
                sole[owner] += 1
            d = math.hypot(samples[p, 0] - tops[first, 0], samples[p, 1] - tops[first, 1])
            needed[first] = max(needed[first], d)
    # a neighbour's reach: the largest radius, and more by what it spares of it
    reach = reach0 + np.minimum(np.maximum(reach0 - needed, 0.0), slack * reach0)
    for p in range(n):
        orphan = True
        for j in range(1, k):
            i = idx[p, j]
            if i < m and dist[p, j] <= reach[i]:
                orphan = False
                break
        if orphan:
            loss[idx[p, 0]] += 1
    return size, sums, bare, sole, loss, bare_total, needed


def cell_sums(samples: np.ndarray, tops: np.ndarray, radius: np.ndarray,
              reach: float, slack: float) -> CellSums:
    """The cells of column ``tops`` (M, 2) (m) with bearing ``radius`` (M,) (m) over the
    slab ``samples`` (N, 2) (m). A neighbour could carry a sample within ``reach`` (m, the
    largest bearing radius) plus what it spares: ``reach`` less its farthest sole
    sample, at most ``slack`` times ``reach``."""
    dist, idx = k_nearest(samples, tops, min(NEIGHBOURS, len(tops)))
    size, sums, bare, sole, loss, bare_total, needed = _sums(
        np.ascontiguousarray(samples, dtype=np.float64), np.ascontiguousarray(tops[:, :2]),
        dist, idx, np.ascontiguousarray(radius, dtype=np.float64), float(reach), float(slack))
    with np.errstate(invalid="ignore", divide="ignore"):
        centre = sums[:, :2] / size[:, None]
        hole = sums[:, 2:] / bare[:, None]
    return CellSums(size, centre, bare, hole, sole, loss, int(bare_total), needed)
