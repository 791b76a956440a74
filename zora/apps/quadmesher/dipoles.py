"""The search for pairs of edge turns that cancel irregular nodes, over a whole check.

A pair is a turn that moves a valence 3-5 pair (or lowers the irregularity itself)
followed by a turn next to it that lowers it; the best pair in the mesh goes first. The
search scores every edge as a first turn once, keeps the scores, and after a pair is made
scores again only the edges whose score can have changed: a score reads the faces of
nodes at most three face rings from the edge, and a turn changes only the faces of its
hexagon, so the edges with an end within three rings of the two hexagons are scored again
(``RINGS``). The pairs it returns are the ones a full scan of the mesh would return, in
the same order (ties go to the smaller edge, then the first turn, then the first second).
"""

from __future__ import annotations

import heapq
from collections.abc import Callable

from zora.apps.quadmesher.topology import QuadMesh, gaining, losing

#: how many face rings around a changed node a first turn's score can read
RINGS = 3

Pair = tuple[int, tuple[int, int, int], tuple[int, int, int]]


class DipoleSearch:
    """Best pairs of turns on ``mesh``: only turns of a-b into c-e with
    ``allowed(a, b, c, e)`` and (for the first turn's four nodes and the second's edge)
    no node in ``blocked``, which grows with every pair made through ``make``.

    An edge is scored in full (both turns tried, every second turn next to them) only
    when it could beat the best pair scored so far: its cheap bound (its best first
    turn's own change, less 4, the most one turn can lower the irregularity) says when
    it cannot. ``full=True`` scores every edge (to check the shortcut against)."""

    def __init__(self, mesh: QuadMesh, allowed: Callable[[int, int, int, int], bool],
                 blocked: set[int], full: bool = False) -> None:
        self.mesh, self.allowed, self.blocked = mesh, allowed, blocked
        around = mesh.around
        irregular = [v for v, f in around.items() if len(f) != 4]
        # a turn changes irregular nodes only if a or b is one or next to one
        self.close = set(irregular).union(*(mesh.neighbours(v) for v in irregular))
        self.scores: dict[tuple[int, int], Pair] = {}  # scored edges that lower it
        self.bounds: dict[tuple[int, int], int] = {}  # edges not scored yet
        self._scored: list[tuple[int, tuple[int, int]]] = []  # heaps, stale entries
        self._pending: list[tuple[int, tuple[int, int]]] = []  # skipped when popped
        for a, b in mesh.edges().tolist():
            self._queue(a, b)
        if full:
            while self._pending:
                self._score_next()

    def best(self) -> Pair | None:
        """The pair that lowers the irregularity most (None if none lowers it)."""
        while True:
            best = self._top(self._scored, self.scores, lambda pair: pair[0])
            bound = self._top(self._pending, self.bounds, lambda bound: bound)
            # an edge not scored yet can only win if its bound is below the best
            # (or equal, and the edge comes first)
            if bound is None or (best is not None and bound >= best):
                return self.scores[best[1]] if best is not None else None
            self._score_next()

    def make(self, pair: Pair) -> None:
        """Make both turns of ``pair`` (from ``best``), block their hexagons and score
        again the edges near them."""
        mesh = self.mesh
        changed: set[int] = set()
        for a, b, turn in pair[1:]:
            hexagon = mesh.hexagon(a, b)
            changed.update(hexagon)
            self.blocked.update(hexagon)
            mesh.rotate(a, b, turn)
        around = mesh.around
        ring = changed.union(*(mesh.neighbours(v) for v in changed))
        for v in ring:
            if len(around[v]) != 4 or any(len(around[n]) != 4 for n in mesh.neighbours(v)):
                self.close.add(v)
            else:
                self.close.discard(v)
        region = set(changed)
        for _ in range(RINGS):
            region |= {n for v in region for fid in around.get(v, ())
                       for n in mesh.faces[fid]}
        for a, b, _ in pair[1:]:  # the turned edges are gone
            self._forget((min(a, b), max(a, b)))
        for edge in {(min(v, n), max(v, n)) for v in region for n in mesh.neighbours(v)}:
            self._forget(edge)
            self._queue(*edge)

    def _forget(self, edge: tuple[int, int]) -> None:
        """Drop the edge's score or bound (its heap entries go stale)."""
        self.scores.pop(edge, None)
        self.bounds.pop(edge, None)

    @staticmethod
    def _top(heap: list, live: dict, key: Callable) -> tuple | None:
        """The smallest (key, edge) in ``heap`` that ``live`` still holds as it is."""
        while heap:
            value, edge = heap[0]
            if edge in live and key(live[edge]) == value:
                return value, edge
            heapq.heappop(heap)
        return None

    def _queue(self, a: int, b: int) -> None:
        bound = self._bound(a, b)
        if bound is not None:
            self.bounds[(a, b)] = bound
            heapq.heappush(self._pending, (bound, (a, b)))

    def _score_next(self) -> None:
        """Score in full the pending edge with the lowest bound."""
        _, edge = heapq.heappop(self._pending)
        if self.bounds.pop(edge, None) is None:
            return
        score = self._score(*edge)
        if score is not None:
            self.scores[edge] = score
            heapq.heappush(self._scored, (score[0], edge))

    def _first_turns(self, a: int, b: int) -> list[tuple[int, int, int, int, list[int]]]:
        """The turns of a-b (a < b) that may start a pair: (turn, gain, c, e, hexagon)."""
        mesh, blocked = self.mesh, self.blocked
        around = mesh.around
        if not (a in self.close or b in self.close) or a in blocked or b in blocked:
            return []
        va, vb = len(around[a]), len(around[b])
        if va < 4 or vb < 4:
            return []
        h = mesh.hexagon(a, b)
        if h is None or len(set(h)) != 6:
            return []
        out = []
        for turn in (0, 1):
            c, e = h[1 + turn], h[4 + turn]
            # rotation_gain(a, b, turn), its cheap parts first
            vc, ve = len(around[c]), len(around[e])
            gain = losing(va) + losing(vb) + gaining(vc) + gaining(ve)
            if gain > 0 or ((va != 4) + (vb != 4) + (vc != 4) + (ve != 4)) < 2 or \
                    c in blocked or e in blocked:
                continue
            if mesh.has_edge(c, e) or not self.allowed(a, b, c, e):
                continue
            out.append((turn, gain, c, e, h))
        return out

    def _bound(self, a: int, b: int) -> int | None:
        """The lowest change a pair starting at a-b could make (None: no pair starts)."""
        turns = self._first_turns(a, b)
        return min(t[1] for t in turns) - 4 if turns else None

    def _score(self, a: int, b: int) -> Pair | None:
        """The best pair whose first turn is edge a-b (a < b), if it lowers the
        irregularity; among equals the first turn, then the first second edge."""
        mesh, blocked, allowed = self.mesh, self.blocked, self.allowed
        around = mesh.around
        best, bar = None, 0
        for turn, gain, c, e, _ in self._first_turns(a, b):
            record = mesh.try_rotate(a, b, turn)
            near = {(min(x, y), max(x, y)) for v in mesh.hexagon(c, e)
                    for x, y in ((v, n) for n in mesh.neighbours(v))}
            for x, y in sorted(near):
                if x in blocked or y in blocked:
                    continue
                vx, vy = len(around[x]), len(around[y])
                # rotation_gain(x, y, t2): x and y's part first (c and e give -2 at best)
                part = losing(vx) + losing(vy)
                if vx < 4 or vy < 4 or gain + part - 2 >= bar:
                    continue
                h = mesh.hexagon(x, y)
                if h is None or len(set(h)) != 6:
                    continue
                for t2 in (0, 1):
                    c2, e2 = h[1 + t2], h[4 + t2]
                    total = gain + part + gaining(len(around[c2])) + gaining(len(around[e2]))
                    if total >= bar or mesh.has_edge(c2, e2) or not allowed(x, y, c2, e2):
                        continue
                    best = (total, (a, b, turn), (x, y, t2))
                    bar = total
            mesh.undo(record)
        return best
