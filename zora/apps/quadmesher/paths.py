"""Chains of mesh edges that follow a line: shortest paths that prefer going straight.

On a quad mesh, an edge chain that turns inside a face (two consecutive edges of one quad)
makes a staircase; pulled onto a plane, the quads along it shear. ``straight_chain``
searches over directed edges, so each turn can cost extra: at a node, leaving along an
edge that shares a face with the arriving one is a turn.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from zora.apps.quadmesher.topology import QuadMesh


def straight_chain(mesh: QuadMesh, ids: np.ndarray, edge_cost: dict[tuple[int, int], float],
                   start: int, end: int, turn_cost: float) -> list[int]:
    """Node ids of the cheapest edge chain from node ``start`` to node ``end``.

    ``edge_cost[(a, b)]`` (both orders) is the cost of an edge; each turn inside a face
    adds ``turn_cost``. Returns ``[start]`` if start is end, and ``[]`` if no chain exists.
    """
    if start == end:
        return [start]
    directed = list(edge_cost)
    index = {e: k for k, e in enumerate(directed)}
    n = len(directed)
    turns = _face_corners(mesh)
    rows, cols, vals = [], [], []
    out_of: dict[int, list[int]] = {}
    for k, (a, _) in enumerate(directed):
        out_of.setdefault(a, []).append(k)
    for k, (a, b) in enumerate(directed):
        for m in out_of.get(b, ()):
            c = directed[m][1]
            if c == a:
                continue
            rows.append(k)
            cols.append(m)
            vals.append(edge_cost[(b, c)] + (turn_cost if (a, b, c) in turns else 0.0))
    # a virtual source joined to every edge leaving ``start`` with that edge's cost
    source = n
    for m in out_of.get(start, ()):
        rows.append(source)
        cols.append(m)
        vals.append(edge_cost[directed[m]])
    graph = csr_matrix((vals, (rows, cols)), shape=(n + 1, n + 1))
    dist, pred = dijkstra(graph, indices=source, return_predecessors=True)
    arriving = [index[(a, end)] for a in _neighbours(edge_cost, end) if (a, end) in index]
    if not arriving:
        return []
    best = min(arriving, key=lambda k: dist[k])
    if not np.isfinite(dist[best]):
        return []
    chain = [end]
    k = best
    while k != source and k >= 0:
        chain.append(directed[k][0])
        k = pred[k]
    return list(reversed(chain))


def _neighbours(edge_cost: dict[tuple[int, int], float], v: int) -> list[int]:
    return [a for (a, b) in edge_cost if b == v]


def _face_corners(mesh: QuadMesh) -> set[tuple[int, int, int]]:
    """(a, b, c) for every two consecutive edges a-b, b-c of a face, in both directions."""
    out = set()
    for f in mesh.faces.values():
        for k in range(4):
            a, b, c = f[k - 1], f[k], f[(k + 1) % 4]
            out.add((a, b, c))
            out.add((c, b, a))
    return out
