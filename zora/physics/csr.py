"""Per-body sums over pair terms, without atomics: a CSR adjacency of body rows.

A relation that computes one term per pair (a spring's force on its a end, say) lists,
for each body row, the pairs that touch it: entry ``s`` adds term s, entry ``~s``
subtracts it (the b end). Each row is then summed by one thread in a fixed order, so
the result is the same bits with any number of threads. The default integrator sums
these terms inside its kernel (``World.fused_terms``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def gathered(i, indptr, entry, per_spring):  # pragma: no cover
    """The sum of the per-spring forces listed for row i (entry s: +, entry ~s: -)."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    for e in range(indptr[i], indptr[i + 1]):
        s = entry[e]
        if s >= 0:
            fx += per_spring[s, 0]
            fy += per_spring[s, 1]
            fz += per_spring[s, 2]
        else:
            s = ~s
            fx -= per_spring[s, 0]
            fy -= per_spring[s, 1]
            fz -= per_spring[s, 2]
    return fx, fy, fz


@njit(cache=True, parallel=True)
def gather_forces(indptr, entry, per_spring, force):  # pragma: no cover
    """force[i] += the per-spring forces listed for row i, for every row."""
    for i in prange(indptr.shape[0] - 1):
        fx, fy, fz = gathered(i, indptr, entry, per_spring)
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz


def build_adjacency(n: int, a_rows: np.ndarray,
                    b_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR per body row of the pairs touching it: entry s for an a end, ~s for a b end."""
    m = len(a_rows)
    src = np.concatenate([a_rows, b_rows])
    entry = np.concatenate([np.arange(m), ~np.arange(m)]).astype(np.int32)
    order = np.argsort(src, kind="stable")
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    return indptr, entry[order]
