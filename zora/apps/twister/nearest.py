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
    """Counting sort of the centres into an nx x ny grid: start offsets and the order."""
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
    for i in range(m):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return start, order


@njit(cache=True, parallel=True)
def _query(points, centres, k, x0, y0, size, nx, ny, start, order,
           dist, idx):  # pragma: no cover
    """dist[p], idx[p]: the k nearest centres of points[p], nearest first (inf and M
    where there are fewer than k)."""
    for p in prange(points.shape[0]):
        px = points[p, 0]
        py = points[p, 1]
        best_d = dist[p]
        best_i = idx[p]
        for j in range(k):
            best_d[j] = np.inf
            best_i[j] = centres.shape[0]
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
            for gy in range(cy - r, cy + r + 1):
                if gy < 0 or gy >= ny:
                    continue
                on_edge_row = gy == cy - r or gy == cy + r
                step = 1 if on_edge_row else 2 * r
                gx = cx - r
                while gx <= cx + r:
                    if 0 <= gx < nx:
                        b = gy * nx + gx
                        for e in range(start[b], start[b + 1]):
                            i = order[e]
                            dx = centres[i, 0] - px
                            dy = centres[i, 1] - py
                            d = math.sqrt(dx * dx + dy * dy)
                            if d < best_d[k - 1] or (d == best_d[k - 1] and i < best_i[k - 1]):
                                j = k - 1
                                while j > 0 and (best_d[j - 1] > d
                                                 or (best_d[j - 1] == d and best_i[j - 1] > i)):
                                    best_d[j] = best_d[j - 1]
                                    best_i[j] = best_i[j - 1]
                                    j -= 1
                                best_d[j] = d
                                best_i[j] = i
                    if r == 0:
                        break
                    gx += step
            if best_d[k - 1] < r * size + margin:
                break
            if cx - r <= 0 and cy - r <= 0 and cx + r >= nx - 1 and cy + r >= ny - 1:
                break  # every bucket seen
            r += 1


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
    start, order = _buckets(centres, lo[0], lo[1], size, nx, ny)
    _query(points, centres, k, lo[0], lo[1], size, nx, ny, start, order, dist, idx)
    return dist, idx
