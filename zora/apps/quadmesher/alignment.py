"""How the mesh lines up with the floor and the openings: the scene's magnetic planes and
the edge chains anchored to them (a part of ``QuadMesher``).

Once the planes are on, ``anchor_paths`` chooses, for the floor line and every side of
every opening, the cheapest chain of mesh edges near it and pulls its nodes onto the
plane (``QuadShape`` applies the pull). The plane arrays are computed once per scene.
"""

from __future__ import annotations

import json
from typing import Any, NamedTuple

import numpy as np
from scipy.sparse.csgraph import dijkstra

from zora.apps.quadmesher.scene import from_dict as scene_from_dict
from zora.apps.quadmesher.stops import FLOOR_REACH, TAKEN_COST, choose_stops, row_cost
from zora.apps.quadmesher.topology import positions_in
from zora.physics.numerics import dot


class PlaneCache(NamedTuple):
    """What the planes of one scene give, computed once per scene."""

    scene: Any
    planes: list  # (name, point, unit normal, arc ends or None)
    sides: list  # per plane: its arc test (3, 2), or None for the floor
    field_sides: tuple  # the openings' sides' normals and arc tests, for the field
    arrays: tuple  # points, normals, arc tests, has-arc: for shape.plane_forces
    floor_marks: np.ndarray  # (6, 3) m: the floor chain's waypoints
    lengths: np.ndarray  # (P,) m: each plane's line along the sphere (arc, floor circle)
    floor_line: np.ndarray  # (400, 3) m: points along the floor line


class Alignment:
    """The QuadMesher's planes and anchored chains (mixed into ``QuadMesher``)."""

    def anchor_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Body rows of the anchored nodes, and a point and unit normal of each one's plane."""
        if len(self._anchor_nodes) == 0:
            return None
        world = self.model.world
        key = (world.bodies.version, len(self._anchor_nodes), id(self._anchor_nodes))
        if self._anchor_rows is None or self._anchor_rows[0] != key:
            planes = self.planes()
            points = np.array([planes[k][1] for k in self._anchor_planes])
            normals = np.array([planes[k][2] for k in self._anchor_planes])
            self._anchor_rows = (key, (self.nodes.rows_of(self._anchor_nodes), points, normals))
        return self._anchor_rows[1]

    def corner_nodes(self) -> set[int]:
        """The node ids the openings' corners are anchored at (each side's first node)."""
        firsts = np.flatnonzero(np.diff(self._anchor_planes, prepend=-1) != 0)
        return {int(self._anchor_nodes[i]) for i in firsts if self._anchor_planes[i] > 0}

    def anchor_paths(self) -> None:
        """Choose, for the floor line and every side of every opening, the chain of mesh
        edges closest to it: the cheapest chain, where an edge costs more the farther its
        ends are from the plane (less if they were anchored to it before, more if another
        line's chain holds them now or held them before this edit) and turning inside a
        quad costs ``turn_cost`` edge lengths; it runs through the line's stops in turn
        (``ChainFinder.through``). The floor's chain comes first, then each opening's
        corners (``_corner_stops``) and sides. Its nodes are then pulled onto the plane,
        so those edges follow the line."""
        from zora.apps.quadmesher.paths import ChainFinder

        mesh = self.mesh
        world = self.model.world
        ids = np.array(mesh.nodes(), dtype=np.int64)
        pos = world.bodies.col("pos")[self.nodes.rows_of(ids)]
        finder = ChainFinder(mesh)
        ei = positions_in(ids, finder.edges)
        length = np.linalg.norm(pos[ei[:, 1]] - pos[ei[:, 0]], axis=1)
        h = self._values["edge_length"]
        turn = self._values["turn_cost"] * h
        detour = 60.0 * length  # per edge: see ChainFinder.through
        scene = self.scene()
        nodes_out: list[int] = []
        planes_out: list[int] = []
        colour = mesh.colours(ids) if self._values["parity_stops"] else None
        all_stops: list[list[int]] = [self._floor_stops(ids, pos)]
        hops = None  # each node's edges from the floor's chain, once it is chosen
        for k, (_, point, normal, arc) in enumerate(self.planes()):
            if k == 1 and colour is not None and self._values["floor_rows"] > 0:
                hops = dijkstra(mesh.graph(ids), directed=False, unweighted=True,
                                min_only=True, indices=np.searchsorted(ids, nodes_out))
            held = np.isin(ids, nodes_out)  # on the chains chosen so far
            if k % 4 == 1:  # an opening's first side: its four corners
                all_stops.extend(self._corner_stops(ids, pos, k, colour, hops, held))
            d = np.abs(dot(pos - point, normal))
            was = np.isin(ids, self._anchor_nodes[self._anchor_planes == k])
            stops = list(all_stops[k])
            free = ~np.isin(ids, stops)
            # a node another plane's path holds (but a shared corner) cannot lie on both:
            # one chosen before now, or one that held it before this edit (the floor,
            # chosen first, took a node of a sill's chain and that side was lost)
            other = np.isin(ids, self._anchor_nodes[self._anchor_planes != k])
            taken = (held | other) & free
            # a chain that runs past an opening's corner and back folds the corner quad
            if arc is not None:
                taken |= ~self.within_arc(pos, k) & free
            cost = d / h + np.where(was, 0.0, 0.25) + np.where(taken, 10.0, 0.0)
            w = length * (1.0 + 6.0 * (cost[ei[:, 0]] + cost[ei[:, 1]]))
            # an edge far from the edge length once on the plane is a bad board: its
            # length then, with both ends moved onto the plane along the sphere
            on = pos - np.outer(dot(pos - point, normal), normal) - scene.centre
            on = scene.centre + on * (scene.radius / np.linalg.norm(on, axis=1))[:, None]
            snapped = np.linalg.norm(on[ei[:, 1]] - on[ei[:, 0]], axis=1) / h
            w += self._values["chain_length_weight"] * h * (snapped - 1.0) ** 2
            chain = finder.through(w, stops, turn, detour)
            for v in dict.fromkeys(chain):
                nodes_out.append(v)
                planes_out.append(k)
        self._anchor_nodes = np.array(nodes_out, dtype=np.int64)
        self._anchor_planes = np.array(planes_out, dtype=np.int64)
        self._anchor_rows = None

    def _floor_stops(self, ids: np.ndarray, pos: np.ndarray) -> list[int]:
        """The nodes the floor's chain runs through (``ids`` sorted, at ``pos``): the nodes
        nearest its six marks round its line, the first again at the end. They are only
        waypoints: the floor's nodes slide along the line, which evens out any count
        between two marks, and its closed chain's count is even anyway."""
        marks = self._plane_cache().floor_marks
        floor = choose_stops(marks, np.zeros(len(marks)), True, pos, ids, None,
                             self._values["edge_length"])
        return [*floor, floor[0]]

    def _corner_stops(self, ids: np.ndarray, pos: np.ndarray, first: int,
                      colour: np.ndarray | None, hops: np.ndarray | None,
                      taken: np.ndarray) -> list[list[int]]:
        """The corners of the opening whose first side is plane ``first``, as each side's
        two stops. With ``parity_stops`` (``colour`` given) its four corners are chosen
        together by the mesh's colours (``stops.choose_stops``), and with ``floor_rows``
        a corner near the floor also by the rows between it and the floor's chain
        (``hops``: each node's edges from that chain); else each is the node nearest
        it. A node on a chain chosen before (``taken``, per node of ``ids``: the
        floor's, another opening's) pays ``stops.TAKEN_COST``: it cannot lie on both
        planes, and the side settled off both (a window's corner on the side of a
        window an edge length away: that side 0 % followed)."""
        planes = self.planes()
        h = self._values["edge_length"]
        lengths = self._plane_cache().lengths
        corners = np.array([arc[0] for _, _, _, arc in planes[first:first + 4]])
        ideal = lengths[first:first + 4] / h
        # a corner node chosen before stays while it is there: it was pulled onto the
        # corner, and another node would have to be pulled there again
        before = [self._anchor_nodes[self._anchor_planes == first + m][:1] for m in range(4)]
        kept = [int(b[0]) if len(b) and np.isin(b[0], ids) else None for b in before]
        extra = np.where(taken, TAKEN_COST, 0.0)[None, :].repeat(4, axis=0)
        if colour is not None and hops is not None:
            # each corner's distance (edge lengths) from the floor line along the sphere
            gap = np.linalg.norm(corners[:, None] - self._plane_cache().floor_line[None],
                                 axis=2).min(axis=1) / h
            near = gap < FLOOR_REACH
            extra[near] += self._values["floor_rows"] * row_cost(hops[None, :],
                                                                 gap[near, None])
        at = choose_stops(corners, ideal, True, pos, ids, colour, h, kept, extra)
        return [[at[m], at[(m + 1) % 4]] for m in range(4)]

    def scene(self):
        if self._scene is None:
            self._scene = scene_from_dict(json.loads(self.model.find("scene").spec))
        return self._scene

    def planes(self) -> list:
        """The scene's magnetic planes (computed once per scene)."""
        return self._plane_cache().planes

    def _plane_cache(self) -> PlaneCache:
        cached = self.__dict__.get("_planes")
        if cached is None or cached.scene is not self.scene():
            from zora.apps.quadmesher.metrics import plane_curve

            planes = self.scene().planes()
            c = self.scene().centre
            sides = []
            for _, _, _, arc in planes:
                if arc is None:
                    sides.append(None)
                    continue
                # (a x d).n > 0 and (d x b).n > 0, as dot products with two fixed vectors
                a, b = arc[0] - c, arc[1] - c
                n = np.cross(a, b)
                sides.append(np.stack([np.cross(n, a), np.cross(b, n)], axis=1))
            arrays = (np.array([p[1] for p in planes], dtype=np.float64).reshape(-1, 3),
                      np.array([p[2] for p in planes], dtype=np.float64).reshape(-1, 3),
                      np.array([np.zeros((3, 2)) if side is None else side for side in sides],
                               dtype=np.float64).reshape(-1, 3, 2),
                      np.array([side is not None for side in sides], dtype=np.bool_))
            _, normals, arc_tests, has_arc = arrays
            field_sides = (normals[has_arc], arc_tests[has_arc])  # the openings' sides
            # the floor's six marks for its chain, and each plane's line length (m) along
            # the sphere (an opening side's arc; the floor's circle all round)
            marks = plane_curve(self.scene(), planes[0][1], planes[0][2], None, count=6)
            floor_line = plane_curve(self.scene(), planes[0][1], planes[0][2], None, count=400)
            lengths = np.zeros(len(planes))
            lengths[0] = np.linalg.norm(floor_line - np.roll(floor_line, 1, axis=0), axis=1).sum()
            for k, (_, point, normal, arc) in enumerate(planes):
                if arc is not None:
                    curve = plane_curve(self.scene(), point, normal, arc, count=200)
                    lengths[k] = np.linalg.norm(np.diff(curve, axis=0), axis=1).sum()
            cached = PlaneCache(self.scene(), planes, sides, field_sides, arrays, marks,
                                lengths, floor_line)
            self._planes = cached
        return cached

    def plane_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The magnetic planes for ``shape.plane_forces``: points (P, 3), unit normals
        (P, 3), arc tests (P, 3, 2) and whether each plane has an arc (P,)."""
        return self._plane_cache().arrays

    def plane_node_rows(self) -> np.ndarray:
        """Body rows of the nodes the planes act on: every node of a face but the anchored
        ones (an anchored node answers to its own plane only: another plane's pull would
        slide it along its line, towards an opening's corner, say)."""
        rows = self.face_rows()
        anchored = self.anchor_rows()
        held = None if anchored is None else anchored[0]
        cached = self.__dict__.get("_plane_nodes")  # (face rows, anchored rows, result)
        if cached is None or cached[0] is not rows or cached[1] is not held:
            node_rows = np.unique(rows)
            if held is not None:
                node_rows = node_rows[~np.isin(node_rows, held)]
            cached = (rows, held, node_rows.astype(np.int64))
            self._plane_nodes = cached
        return cached[2]

    def field_sides(self) -> tuple[np.ndarray, np.ndarray]:
        """The openings' sides for the direction field: their planes' normals (S, 3) and
        arc tests (S, 3, 2), as ``field.cross_field`` takes them."""
        return self._plane_cache().field_sides

    def within_arc(self, points: np.ndarray, plane: int) -> np.ndarray:
        """Which points lie (seen from the centre) between the ends of plane number
        ``plane``'s arc; all of them for a plane without one (the floor)."""
        sides = self._plane_cache().sides[plane]
        if sides is None:
            return np.ones(len(points), dtype=bool)
        offsets = points - self.scene().centre
        return (dot(offsets, sides[:, 0]) > 0) & (dot(offsets, sides[:, 1]) > 0)
