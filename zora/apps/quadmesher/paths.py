"""Chains of mesh edges that follow a line: shortest paths that prefer going straight.

On a quad mesh, an edge chain that turns inside a face (two consecutive edges of one quad)
makes a staircase; pulled onto a plane, the quads along it shear. ``ChainFinder`` searches
over directed edges, so each turn can cost extra: at a node, leaving along an edge that
shares a face with the arriving one is a turn. The search graph is built once per mesh
and reused for every line and every set of edge costs.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from zora.apps.quadmesher.topology import QuadMesh


class ChainFinder:
    """Cheapest edge chains on ``mesh`` between nodes, with a price for turning.

    ``edges`` (E, 2) are the mesh's undirected edges (node ids), in the order the edge
    costs given to ``chain`` follow.
    """

    def __init__(self, mesh: QuadMesh) -> None:
        self.edges = mesh.edges()
        e = self.edges
        n = len(e)
        # directed edge k < n runs e[k, 0] -> e[k, 1]; k + n runs the other way
        self.tail = np.concatenate([e[:, 0], e[:, 1]])
        self.head = np.concatenate([e[:, 1], e[:, 0]])
        self.undirected = np.concatenate([np.arange(n), np.arange(n)])
        order = np.argsort(self.tail, kind="stable")
        tails = self.tail[order]
        # transitions (u->v) then (v->w), w != u
        starts = np.searchsorted(tails, self.head, side="left")
        ends = np.searchsorted(tails, self.head, side="right")
        counts = ends - starts
        src = np.repeat(np.arange(2 * n), counts)
        # the positions starts[k] .. ends[k] - 1 in ``order``, for every directed edge k
        offsets = np.arange(len(src)) + np.repeat(starts - (np.cumsum(counts) - counts),
                                                  counts)
        dst = order[offsets]
        keep = self.head[dst] != self.tail[src]
        self.src, self.dst = src[keep], dst[keep]
        # a turn: u -> v -> w runs along two sides of one face (corner at v), either way
        faces = mesh.face_array()
        ids = np.unique(faces)
        size = len(ids)

        def code(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
            u, v, w = (np.searchsorted(ids, x) for x in (u, v, w))
            return (u * size + v) * size + w

        corners = np.concatenate([code(faces[:, k - 1], faces[:, k], faces[:, (k + 1) % 4])
                                  for k in range(4)] +
                                 [code(faces[:, (k + 1) % 4], faces[:, k], faces[:, k - 1])
                                  for k in range(4)])
        self.turn = np.isin(code(self.tail[self.src], self.head[self.src],
                                 self.head[self.dst]), corners).astype(np.float64)
        self.n_states = 2 * n

    def chain(self, costs: np.ndarray, start: int, end: int, turn_cost: float) -> list[int]:
        """Node ids of the cheapest chain from node ``start`` to node ``end``, where edge k
        of ``edges`` costs ``costs[k]`` and each turn inside a face ``turn_cost``.
        ``[start]`` if start is end; ``[]`` if no chain joins them."""
        if start == end:
            return [start]
        c = np.asarray(costs, dtype=np.float64)[self.undirected]
        source = self.n_states  # a virtual state before every edge leaving start
        leaving = np.flatnonzero(self.tail == start)
        rows = np.concatenate([self.src, np.full(len(leaving), source)])
        cols = np.concatenate([self.dst, leaving])
        vals = np.concatenate([c[self.dst] + turn_cost * self.turn, c[leaving]])
        graph = csr_matrix((vals, (rows, cols)), shape=(source + 1, source + 1))
        dist, pred = dijkstra(graph, indices=source, return_predecessors=True)
        arriving = np.flatnonzero(self.head == end)
        if len(arriving) == 0:
            return []
        best = int(arriving[np.argmin(dist[arriving])])
        if not np.isfinite(dist[best]):
            return []
        out = [end]
        k = best
        while k != source and k >= 0:
            out.append(int(self.tail[k]))
            k = int(pred[k])
        return list(reversed(out))

    def through(self, costs: np.ndarray, stops: list[int], turn_cost: float,
                detour: np.ndarray) -> list[int]:
        """Node ids of the chain through ``stops`` in turn, each stretch between two stops
        the cheapest (``chain``), where an edge that touches a node of a stretch before, or
        another stop, costs ``detour[k]`` more. Without it, the way round the whole floor
        along the chain chosen so far cost less than the short way over nodes off the
        plane: a stretch ran back (10 % of a floor held by no chain), or, where a join had
        left a gap in its own part of the line, round over the stops to come, and the
        stretches after it ran off the line to reach them (a window's sill taken for the
        floor, and that window's side lost)."""
        chain: list[int] = []
        avoid = set(stops)
        for a, b in itertools.pairwise(stops):
            others = np.fromiter(avoid - {a, b}, dtype=np.int64)
            touching = np.isin(self.edges, others).any(axis=1)
            segment = self.chain(np.where(touching, costs + detour, costs), a, b, turn_cost)
            avoid.update(segment)
            chain.extend(segment)
        return chain
