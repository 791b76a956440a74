"""The QuadMesher's shape grammar: a closed quad mesh and the three edits that keep it one.

Faces are quads of node ids, counter-clockwise seen from outside. The edits:

* ``split(v, i)``: the inverse of a diagonal collapse. Node v's fan of faces is cut along
  two of its edges, ``i`` and the one opposite; the faces on one side move to a new node
  w and a new quad (v, n_i, w, n_j) fills the gap. V+1, E+2, F+1.
* ``collapse(f, k)``: a diagonal collapse. Face f is removed and its opposite nodes
  ``f[k]`` and ``f[k+2]`` become one. V-1, E-2, F-1.
* ``remove_doublet(v)``: a node with only two faces (they then share three nodes) is
  removed and its two faces become one. V-1, E-2, F-1.
* ``rotate(a, b, turn)``: the edge a-b between two quads is replaced by another diagonal
  of the hexagon they form (``turn`` 0 or 1 picks which): a and b lose a face, the new
  edge's ends gain one. V, E, F unchanged; used to pair off nodes of valence 3 and 5.
* ``split_strip(strip, mids)``: every quad of a strip (the chain of quads through
  opposite edges, ``strip(a, b)``) is cut in two along it, a new node halving each edge
  it crosses. V+n, E+2n, F+n; no node's valence changes, the new ones have four.

Each keeps every face a quad and the mesh closed, manifold and oriented; each refuses
(returns ``None``) an edit that would not.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from typing import Any

import numpy as np


class QuadMesh:
    """A closed, oriented quad mesh over integer node ids."""

    def __init__(self, faces: Iterable[Iterable[int]]) -> None:
        self.faces: dict[int, tuple[int, int, int, int]] = {}
        self._next = 0
        self._around: dict[int, set[int]] = defaultdict(set)
        self._version = 0  # grows with every face added or removed
        self._edges: tuple[int, np.ndarray] | None = None
        self._graph: tuple[int, Any] | None = None  # version, sparse matrix
        for f in faces:
            self._add(tuple(int(v) for v in f))

    # -- bookkeeping --------------------------------------------------------------------------

    def _add(self, face: tuple[int, ...]) -> int:
        if len(face) != 4 or len(set(face)) != 4:
            raise ValueError(f"not a quad of four distinct nodes: {face}")
        fid = self._next
        self._next += 1
        self._version += 1
        self.faces[fid] = face  # type: ignore[assignment]
        for v in face:
            self._around[v].add(fid)
        return fid

    def _remove(self, fid: int) -> tuple[int, int, int, int]:
        face = self.faces.pop(fid)
        self._version += 1
        for v in face:
            self._around[v].discard(fid)
            if not self._around[v]:
                del self._around[v]
        return face

    def nodes(self) -> list[int]:
        """Node ids in use, sorted."""
        return sorted(self._around)

    @property
    def version(self) -> int:
        """Grows with every face added or removed (caches of the structure key on it)."""
        return self._version

    @property
    def around(self) -> dict[int, set[int]]:
        """The face ids around each node in use (read only: edit through the grammar)."""
        return self._around

    def faces_of(self, v: int) -> set[int]:
        return set(self._around.get(v, ()))

    def valence(self, v: int) -> int:
        return len(self._around.get(v, ()))

    def valences(self, ids: np.ndarray) -> np.ndarray:
        """The valence of every node in the id array ``ids`` (any shape; same shape)."""
        ids = np.asarray(ids, dtype=np.int64)
        around = self._around
        flat = [len(around.get(v, ())) for v in ids.ravel().tolist()]
        return np.array(flat, dtype=np.int64).reshape(ids.shape)

    def edges(self) -> np.ndarray:
        """(E, 2) unique edges (smaller id first), sorted (cached until the next edit; a
        copy, the caller may keep it)."""
        if self._edges is None or self._edges[0] != self._version:
            self._edges = (self._version, face_edges(self.face_array()))
        return self._edges[1].copy()

    def graph(self, ids: np.ndarray) -> Any:
        """The edges as a symmetric scipy sparse matrix over the positions in the sorted
        id array ``ids`` (all the mesh's nodes), for its graph searches (cached until the
        next edit)."""
        from scipy.sparse import csr_matrix

        cached = self._graph
        if cached is None or cached[0] != self._version:
            e = positions_in(ids, self.edges())
            n = len(ids)
            cached = (self._version, csr_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])),
                                                shape=(n, n)))
            self._graph = cached
        return cached[1]

    def colours(self, ids: np.ndarray) -> np.ndarray | None:
        """0 or 1 for every node in the sorted id array ``ids`` (all the mesh's nodes), the
        two ends of every edge told apart; None if no such colouring exists. A closed quad
        mesh of a sphere always has one (its faces' four-cycles make every cycle even),
        and every edit keeps it: so an edge chain between two nodes of one colour has an
        even number of edges, between two of different colours an odd one."""
        from scipy.sparse.csgraph import breadth_first_order

        graph = self.graph(ids)
        n = len(ids)
        colour = np.full(n, -1, dtype=np.int64)
        for start in range(n):  # every connected part from its first node
            if colour[start] >= 0:
                continue
            order, pred = breadth_first_order(graph, start, directed=False)
            colour[start] = 0
            for v in order[1:].tolist():  # a node comes after its predecessor
                colour[v] = 1 - colour[pred[v]]
        a, b = graph.nonzero()  # every edge
        if (colour[a] == colour[b]).any():
            return None
        return colour

    def face_array(self) -> np.ndarray:
        """(F, 4) faces in face-id order."""
        return np.array([self.faces[k] for k in sorted(self.faces)], dtype=np.int64).reshape(-1, 4)

    def euler(self) -> int:
        return len(self._around) - len(self.edges()) + len(self.faces)

    def fan(self, v: int) -> tuple[list[int], list[int]]:
        """Faces around v in order, and the neighbours between them: face k lies between
        neighbour k (the node after v in it) and neighbour k+1 (the node before v)."""
        faces = self._around[v]
        by_next = {}
        for fid in faces:
            f = self.faces[fid]
            k = f.index(v)
            by_next[f[(k + 1) % 4]] = fid
        start = next(iter(sorted(faces)))
        order, neighbours = [], []
        fid = start
        for _ in range(len(faces)):
            f = self.faces[fid]
            k = f.index(v)
            order.append(fid)
            neighbours.append(f[(k + 1) % 4])
            prev = f[(k - 1) % 4]
            fid = by_next.get(prev)
            if fid is None:
                raise ValueError(f"node {v}: its faces do not close around it")
        if fid != start:
            raise ValueError(f"node {v}: its faces form more than one fan")
        return order, neighbours

    def has_edge(self, a: int, b: int) -> bool:
        for fid in self._around.get(a, ()):
            f = self.faces[fid]
            k = f.index(a)
            if b in (f[(k + 1) % 4], f[(k - 1) % 4]):
                return True
        return False

    def is_corner(self, a: int, b: int, c: int) -> bool:
        """Whether a, b, c are consecutive corners of one face (a chain turning at b)."""
        for fid in self._around.get(b, ()):
            f = self.faces[fid]
            k = f.index(b)
            if {f[k - 1], f[(k + 1) % 4]} == {a, c}:
                return True
        return False

    # -- the grammar ----------------------------------------------------------------------------

    def split(self, v: int, i: int, w: int) -> int | None:
        """Split node v into v and the new node id w along neighbour i of its fan and the
        one opposite; returns the new face id, or None if v has fewer than four faces."""
        order, nbrs = self.fan(v)
        k = len(order)
        if k < 4 or w in self._around:
            return None
        i %= k
        j = (i + k // 2) % k
        moving = [order[(i + m) % k] for m in range((j - i) % k)]
        for fid in moving:
            face = self._remove(fid)
            self._add(tuple(w if x == v else x for x in face))
        return self._add((v, nbrs[i], w, nbrs[j]))

    def strip(self, a: int, b: int) -> list[tuple[int, tuple[int, int, int, int]]] | None:
        """The strip of quads (a chord) that crosses edge a-b, from the face that holds
        a-b counter-clockwise round to the other: each face as (id, its nodes from the
        edge it is entered by, (p, q, r, s) with rungs p-q and r-s). None if a-b is no
        edge or the strip crosses itself."""
        out: list[tuple[int, tuple[int, int, int, int]]] = []
        seen: set[int] = set()
        p, q = a, b
        while True:
            fid = self._face_holding(p, q)
            if fid is None:
                return None
            if fid in seen:
                return None  # back at a face by another edge: the strip crosses itself
            seen.add(fid)
            f = self.faces[fid]
            k = f.index(p)
            r, s = f[(k + 2) % 4], f[(k + 3) % 4]
            out.append((fid, (p, q, r, s)))
            p, q = s, r
            if (p, q) == (a, b):
                return out

    def strips(self) -> list[list[tuple[int, tuple[int, int, int, int]]]]:
        """Every strip of quads that does not cross itself, each once (``strip``)."""
        covered: set[tuple[int, int]] = set()
        out = []
        for a, b in self.edges().tolist():
            if (a, b) in covered:
                continue
            covered.add((a, b))
            found = self.strip(a, b) if self._face_holding(a, b) is not None else \
                self.strip(b, a)
            if found is None:
                continue
            covered.update((min(p, q), max(p, q)) for _, (p, q, _, _) in found)
            out.append(found)
        return out

    def split_strip(self, strip: list[tuple[int, tuple[int, int, int, int]]],
                    mids: list[int]) -> None:
        """Cut every quad of ``strip`` (from ``strip``) in two along the strip: the new
        node ``mids[i]`` halves the edge face i is entered by. Every node keeps its
        valence and the new ones have four faces. V+n, E+2n, F+n for n faces."""
        if len(mids) != len(strip) or set(mids) & set(self._around):
            raise ValueError("split_strip needs one new node id per face of the strip")
        n = len(strip)
        for i, (fid, (p, q, r, s)) in enumerate(strip):
            m, m2 = mids[i], mids[(i + 1) % n]
            self._remove(fid)
            self._add((p, m, m2, s))
            self._add((m, q, r, m2))

    def _face_holding(self, a: int, b: int) -> int | None:
        """The face with the edge a-b counter-clockwise (a then b), if any."""
        for fid in self._around.get(a, ()):
            f = self.faces[fid]
            if f[(f.index(a) + 1) % 4] == b:
                return fid
        return None

    def collapse(self, fid: int, k: int) -> tuple[int, int] | None:
        """Remove face fid and merge its node f[k+2] into f[k]; returns (kept, removed)."""
        f = self.faces[fid]
        a, b, c, d = (f[(k + m) % 4] for m in range(4))
        if self.has_edge(a, c) or self.valence(b) < 3 or self.valence(d) < 3:
            return None
        shared = (self._around[a] & self._around[c]) - {fid}
        if shared:
            return None
        # no face around c may already hold a's other neighbours in a way that would make
        # a face hold a twice or create a duplicate edge
        nbrs_a = self.neighbours(a)
        nbrs_c = self.neighbours(c) - {b, d}
        if nbrs_a & nbrs_c:
            return None
        self._remove(fid)
        for other in sorted(self._around.get(c, ())):  # face ids in a fixed order
            face = self._remove(other)
            self._add(tuple(a if x == c else x for x in face))
        return a, c

    def neighbours(self, v: int) -> set[int]:
        """The nodes joined to v by an edge."""
        out = set()
        for fid in self._around.get(v, ()):
            f = self.faces[fid]
            k = f.index(v)
            out.update((f[(k + 1) % 4], f[(k - 1) % 4]))
        return out

    def remove_doublet(self, v: int) -> int | None:
        """Remove node v of valence two, joining its two faces; returns the new face id."""
        if self.valence(v) != 2:
            return None
        f1, f2 = (self.faces[fid] for fid in sorted(self._around[v]))
        k1, k2 = f1.index(v), f2.index(v)
        r1 = [f1[(k1 + m) % 4] for m in range(4)]  # v, x, p, y
        r2 = [f2[(k2 + m) % 4] for m in range(4)]  # v, y, q, x
        x, p, y = r1[1], r1[2], r1[3]
        if r2[1] != y or r2[3] != x:
            r1, r2 = r2, r1
            x, p, y = r1[1], r1[2], r1[3]
        q = r2[2]
        if p == q or self.has_edge(p, q):
            return None
        for fid in list(self._around[v]):
            self._remove(fid)
        return self._add((x, p, y, q))

    def hexagon(self, a: int, b: int) -> list[int] | None:
        """The six nodes around the two faces on edge a-b, counter-clockwise from a
        (a, e, f, b, c, d for faces (a, b, c, d) and (b, a, e, f)); None if a-b is no edge."""
        f1 = f2 = None
        for fid in self._around.get(a, ()):
            f = self.faces[fid]
            k = f.index(a)
            if f[(k + 1) % 4] == b:
                f1 = f
            elif f[(k - 1) % 4] == b:
                f2 = f
        if f1 is None or f2 is None:
            return None
        k1, k2 = f1.index(a), f2.index(b)
        c, d = f1[(k1 + 2) % 4], f1[(k1 + 3) % 4]
        e, f = f2[(k2 + 2) % 4], f2[(k2 + 3) % 4]
        return [a, e, f, b, c, d]

    def rotate(self, a: int, b: int, turn: int) -> tuple[int, int] | None:
        """Replace edge a-b by the hexagon's diagonal e-c (turn 0) or f-d (turn 1); returns
        the new edge, or None if a or b would keep fewer than three faces or the edge
        exists already."""
        h = self.hexagon(a, b)
        if h is None or len(set(h)) != 6 or self.valence(a) < 4 or self.valence(b) < 4:
            return None
        t = 1 + (turn % 2)  # the new diagonal joins h[t] and h[t + 3]
        if self.has_edge(h[t], h[t + 3]):
            return None
        for fid in list(self._around[a] & self._around[b]):
            self._remove(fid)
        self._add(tuple(h[(t + m) % 6] for m in range(4)))
        self._add(tuple(h[(t + 3 + m) % 6] for m in range(4)))
        return h[t], h[t + 3]

    def rotation_gain(self, a: int, b: int, turn: int) -> tuple[int, tuple[int, int]] | None:
        """How the irregularity (summed |valence - 4|) changes if edge a-b turns, and the
        new edge; None if ``rotate`` would refuse."""
        h = self.hexagon(a, b)
        if h is None or len(set(h)) != 6:
            return None
        c, e = h[1 + turn % 2], h[4 + turn % 2]
        va, vb, vc, ve = self.valence(a), self.valence(b), self.valence(c), self.valence(e)
        if va < 4 or vb < 4 or self.has_edge(c, e):
            return None
        return losing(va) + losing(vb) + gaining(vc) + gaining(ve), (c, e)

    def irregularity(self) -> int:
        """Summed |valence - 4| over the nodes (8 at least on a closed quad mesh)."""
        return sum(abs(len(f) - 4) for f in self._around.values())

    def try_rotate(self, a: int, b: int, turn: int) -> tuple | None:
        """``rotate``, returning what ``undo`` needs to put the mesh back exactly (face ids
        included), or None if the edit was refused."""
        before = self._next
        removed = [(fid, self.faces[fid]) for fid in sorted(self._around.get(a, set()) &
                                                             self._around.get(b, set()))]
        cached = self._edges[1] if self._edges and self._edges[0] == self._version else None
        edge = self.rotate(a, b, turn)
        if edge is None:
            return None
        return edge, removed, list(range(before, self._next)), before, cached

    def undo(self, record: tuple) -> None:
        """Reverse the edit ``try_rotate`` made."""
        _, removed, added, before, cached = record
        for fid in added:
            self._remove(fid)
        for fid, face in removed:
            self.faces[fid] = face
            for v in face:
                self._around[v].add(fid)
        self._next = before
        if cached is not None:  # the mesh is as it was: so are its edges
            self._edges = (self._version, cached)

    # -- checks -------------------------------------------------------------------------------

    def problems(self) -> list[str]:
        """What is wrong with the mesh (empty if it is a closed, oriented quad manifold)."""
        out = []
        directed: dict[tuple[int, int], int] = {}
        for fid, f in self.faces.items():
            if len(set(f)) != 4:
                out.append(f"face {fid} {f} repeats a node")
            for k in range(4):
                e = (f[k], f[(k + 1) % 4])
                if e in directed:
                    out.append(f"edge {e} is used twice in one direction")
                directed[e] = fid
        for (a, b) in directed:
            if (b, a) not in directed:
                out.append(f"edge {(a, b)} has one face (the mesh is open)")
        for v in self._around:
            try:
                self.fan(v)
            except ValueError as exc:
                out.append(str(exc))
        return out


def losing(valence: int) -> int:
    """How a node's |valence - 4| changes when it loses a face (a turned edge's ends)."""
    return abs(valence - 5) - abs(valence - 4)


def gaining(valence: int) -> int:
    """How a node's |valence - 4| changes when it gains a face (a new edge's ends)."""
    return abs(valence - 3) - abs(valence - 4)


def rhombic_dodecahedron(radius: float = 1.0) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """14 nodes (8 cube corners, 6 octahedron tips) on a sphere of ``radius`` and the 12
    rhombic faces, counter-clockwise seen from outside."""
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    tips = np.array([[2, 0, 0], [-2, 0, 0], [0, 2, 0], [0, -2, 0], [0, 0, 2], [0, 0, -2]],
                    float)
    points = np.vstack([cube, tips])
    faces = []
    for t in range(6):
        tip = points[8 + t]
        axis = np.flatnonzero(tip)[0]
        # the four cube corners on the tip's side, in order around the axis
        side = [c for c in range(8) if cube[c, axis] * tip[axis] > 0]
        others = [a for a in range(3) if a != axis]
        side.sort(key=lambda c: np.arctan2(cube[c, others[1]], cube[c, others[0]]))
        for m in range(4):
            c1, c2 = side[m], side[(m + 1) % 4]
            # the face's fourth node: the tip of the neighbouring axis between c1 and c2
            mid = (cube[c1] + cube[c2]) / 2
            mid[axis] = 0
            other_tip = 8 + int(np.argmin(np.linalg.norm(tips - 2 * mid, axis=1)))
            if t < other_tip - 8:
                faces.append((8 + t, c1, other_tip, c2))
    points = points / np.linalg.norm(points, axis=1, keepdims=True) * radius
    oriented = []
    for f in faces:
        p = points[list(f)]
        normal = np.cross(p[1] - p[0], p[3] - p[0])
        oriented.append(f if normal @ p.mean(axis=0) > 0 else (f[0], f[3], f[2], f[1]))
    return points, oriented


def cube(radius: float = 1.0, cuts: int = 2) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """A cube's surface, each side cut into ``cuts`` x ``cuts`` quads, on a sphere of
    ``radius`` (equal angles along each cut, the gnomonic grid): (nodes, quads
    counter-clockwise seen from outside). 8 nodes have three faces, all others four."""
    t = np.tan(np.linspace(-1.0, 1.0, cuts + 1) * np.pi / 4)
    index: dict[tuple[int, int, int], int] = {}
    points: list[np.ndarray] = []
    faces = []

    def node(p: np.ndarray) -> int:
        key = tuple(round(float(x) * 1e6) for x in p)
        if key not in index:
            index[key] = len(points)
            points.append(p / np.linalg.norm(p) * radius)
        return index[key]

    for axis in range(3):
        u, w = (axis + 1) % 3, (axis + 2) % 3
        for sign in (-1.0, 1.0):
            for i in range(cuts):
                for j in range(cuts):
                    quad = []
                    for a, b in ((i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)):
                        p = np.zeros(3)
                        p[axis], p[u], p[w] = sign, t[a], t[b]
                        quad.append(node(p))
                    faces.append(tuple(quad) if sign > 0 else tuple(quad[::-1]))
    return np.array(points), faces


def face_edges(faces: np.ndarray) -> np.ndarray:
    """The edges (E, 2) of quads ``faces`` (F, 4) of node ids or indices, each once, the
    smaller first, sorted."""
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 4)
    a, b = f.ravel(), np.roll(f, -1, axis=1).ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    # one int64 key per pair sorts as the pairs do (ids are below 2^31 here)
    span = int(hi.max()) + 1 if hi.size else 1
    key = np.unique(lo * span + hi) if span < 2**31 else None
    if key is None:
        pairs = np.unique(np.stack([lo, hi], axis=1), axis=0)
    else:
        pairs = np.stack([key // span, key % span], axis=1)
    return pairs.reshape(-1, 2)


def positions_in(base: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Where each of ``ids`` stands in the id array ``base`` (every id must be in it)."""
    ids = np.asarray(ids, dtype=np.int64)
    if ids.size == 0:
        return ids.copy()
    order = np.argsort(base, kind="stable")
    return order[np.searchsorted(base, ids, sorter=order)]
