"""The k nearest plan centres of many points, by a grid of buckets (a numba kernel).

The swarm asks this once a simulated second: for each of some 30,000 slab samples, the
eight column tops nearest to it. The tops are few (about 150) and spread evenly, so a
uniform grid of buckets, about two tops to a bucket, finds them with a few dozen
distances per sample; a k-d tree spends most of its time walking its nodes. The result
is exact (the same neighbours and distances as a k-d tree, nearest first, ties broken by
the lower index), and each sample is written by one thread, so any number of threads
gives the same bits.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

PER_BUCKET = 2.0


@njit(cache=True)
def _buckets(centres, x0, y0, size, nx, ny):  # pragma: no cover
    """Counting sort of the centres into an nx x ny grid: each bucket's start offset, the
    centres' indices in bucket order and their coordinates in that order."""
    m = centres.shape[0]
    cell = np.empty(m, dtype=np.int64)
    count = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(m):
        cx = min(max(int((centres[i, 0] - x0) / size), 0), nx - 1)
        cy = min(max(int((centres[i, 1] - y0) / size), 0), ny - 1)
        cell[i] = cy * nx + cx
        count[cell[i] + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    order = np.empty(m, dtype=np.int64)
    xy = np.empty((m, 2))
    for i in range(m):
        e = fill[cell[i]]
        order[e] = i
        xy[e, 0] = centres[i, 0]
        xy[e, 1] = centres[i, 1]
        fill[cell[i]] += 1
    return start, order, xy


@njit(cache=True, parallel=True)
def _query(points, m, k, x0, y0, size, nx, ny, start, order, xy,
           dist, idx):  # pragma: no cover
    """dist[p], idx[p]: the k nearest of the m centres (``xy`` in bucket order) of
    points[p], nearest first (inf and m where there are fewer than k). The search runs
    on squared distances, as a k-d tree's does."""
    for p in prange(points.shape[0]):
        px = points[p, 0]
        py = points[p, 1]
        best_d = dist[p]  # squared while searching
        best_i = idx[p]
        for j in range(k):
            best_d[j] = np.inf
            best_i[j] = m
        worst, worst_i = np.inf, m
        fx = (px - x0) / size
        fy = (py - y0) / size
        cx = min(max(math.floor(fx), 0), nx - 1)
        cy = min(max(math.floor(fy), 0), ny - 1)
        # the nearest a centre outside ring r can be: r buckets and the way to the edge
        # of the point's own bucket (a point off the grid: from the grid's edge)
        margin = min(fx - cx, cx + 1 - fx, fy - cy, cy + 1 - fy)
        margin = max(margin, 0.0) * size
        r = 0
        while True:
            for gy in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
                on_edge_row = gy == cy - r or gy == cy + r
                step = 1 if on_edge_row else 2 * r
                gx = cx - r
                while gx <= cx + r:
                    if 0 <= gx < nx:
                        b = gy * nx + gx
                        for e in range(start[b], start[b + 1]):
                            dx = xy[e, 0] - px
                            dy = xy[e, 1] - py
                            d = dx * dx + dy * dy
                            if d > worst:
                                continue
                            i = order[e]
                            if d == worst and i > worst_i:
                                continue
                            j = k - 1
                            while j > 0 and (best_d[j - 1] > d
                                             or (best_d[j - 1] == d and best_i[j - 1] > i)):
                                best_d[j] = best_d[j - 1]
                                best_i[j] = best_i[j - 1]
                                j -= 1
                            best_d[j] = d
                            best_i[j] = i
                            worst, worst_i = best_d[k - 1], best_i[k - 1]
                    if r == 0:
                        break
                    gx += step
            reach = r * size + margin
            if worst < reach * reach * (1.0 - 1e-12):
                break
            if cx - r <= 0 and cy - r <= 0 and cx + r >= nx - 1 and cy + r >= ny - 1:
                break  # every bucket seen
            r += 1
        for j in range(k):
            best_d[j] = math.sqrt(best_d[j])


def k_nearest(points: np.ndarray, centres: np.ndarray,
              k: int) -> tuple[np.ndarray, np.ndarray]:
    """For plan points (N, 2) (m): the distances (N, k) to their k nearest of ``centres``
    (M, 2) (m), nearest first, and those centres' indices (N, k). With fewer than k
    centres the rest are inf and M, as scipy's k-d tree gives them."""
    points = np.ascontiguousarray(points, dtype=np.float64)[:, :2]
    centres = np.ascontiguousarray(centres, dtype=np.float64)[:, :2]
    n, m = len(points), len(centres)
    if n == 0 or m == 0 or k == 0:
        return np.full((n, k), np.inf), np.full((n, k), m, dtype=np.int64)
    dist = np.empty((n, k))
    idx = np.empty((n, k), dtype=np.int64)
    lo = centres.min(axis=0)
    hi = centres.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    size = float(max(math.sqrt(span[0] * span[1] * PER_BUCKET / m), span.max() / 4096, 1e-9))
    nx = int(span[0] / size) + 1
    ny = int(span[1] / size) + 1
    start, order, xy = _buckets(centres, lo[0], lo[1], size, nx, ny)
    _query(points, m, k, lo[0], lo[1], size, nx, ny, start, order, xy, dist, idx)
    return dist, idx
