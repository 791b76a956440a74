"""The growing quad mesh: nodes on springs to the centre, edges, diagonals, and the rules.

Components, as in the paper: the centre (a fixed particle); nodes (a particle group, each
tied to the centre by one group-endpoint spring whose rest length is the current
radius); edges (springs at the target edge length); diagonals (springs whose rest length
follows the mesh's edge lengths, so each quad tends to a rectangle); and, in the
``QuadShape`` relation, the diagonal connections (the two diagonals' midpoints pulled
together: convex and as planar as possible) and the magnetic planes (nodes near a plane
are pulled onto it, face centres near it pushed off, so edges line up along it).

The ``QuadMesher`` agent grows the radius to its target, then switches the planes on,
and every ``check_every`` seconds edits the topology with the shape grammar of
``topology.py``: it splits nodes whose edges pull too hard, collapses quads deformed
beyond ``join_ratio``, removes doublets and turns edges to pair off nodes of valence 3
and 5.

Alignment comes in three parts. While the mesh grows and edits, ``QuadShape`` turns every
edge towards a cross field (``field.py``: horizontal and vertical, along the opening sides
near them), so the rows already run along the lines. Once the planes are on, the mesher
anchors the cheapest edge chain near each line to its plane (``anchor_paths``). Then the
grammar cleans up along them: a chain step the plane has flattened is turned straight
(``_straighten_steps``) and pairs of edge turns move and cancel 3-5 pairs
(``_move_dipoles``). After ``edit_time`` the edits, the planes and the field stop and the
anchored chains hold the alignment while the physics comes to rest.
"""

from __future__ import annotations

import itertools
import json
import math
from typing import Any

import numpy as np

import zora
from zora.apps.quadmesher.field import add_alignment_forces
from zora.apps.quadmesher.scene import from_dict as scene_from_dict
from zora.apps.quadmesher.shape import diagonal_rest_lengths, plane_forces, quad_shape_forces
from zora.apps.quadmesher.topology import QuadMesh, rhombic_dodecahedron
from zora.core.errors import ModelDegenerate
from zora.physics.world import HELD, State, World


def positions_in(base: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Where each of ``ids`` stands in the id array ``base`` (every id must be in it)."""
    ids = np.asarray(ids, dtype=np.int64)
    if ids.size == 0:
        return ids.copy()
    order = np.argsort(base, kind="stable")
    return order[np.searchsorted(base, ids, sorter=order)]


class QuadShape(zora.Relation, type_name="quadmesher.QuadShape"):
    """Diagonal connections of every quad and the magnetic planes (a per-instance relation)."""

    per_instance = True
    connection_stiffness = zora.Property("float", 20.0, unit="N/m", min=0.0,
                                         doc="pull between the midpoints of a quad's diagonals")
    plane_stiffness = zora.Property("float", 0.0, unit="N/m", min=0.0,
                                    doc="pull of a magnetic plane on nodes near it (0: off)")
    plane_reach = zora.Property("float", 0.25, unit="m", min=0.0,
                                doc="distance within which a plane acts")
    anchor_stiffness = zora.Property("float", 6000.0, unit="N/m", min=0.0,
                                     doc="pull of a magnetic plane on the nodes of the edge "
                                         "path anchored to it")

    field_stiffness = zora.Property("float", 80.0, unit="N/m", min=0.0,
                                    doc="pull turning each edge towards the directions "
                                        "along and across the floor line and the "
                                        "openings' sides (0: off)")

    def __init__(self, name: str | None = None, **props: Any) -> None:
        super().__init__(name or "shape", **props)

    def add_forces(self, world: World, state: State) -> None:
        mesher = self._parent
        rows = mesher.face_rows()
        if rows is None or len(rows) == 0:
            return
        pos = state.pos
        quad_shape_forces(pos, rows, self._values["connection_stiffness"],
                          mesher.find("diagonals").stiffness, state.force)
        if self._values["field_stiffness"] > 0 and mesher.align_edges and not mesher.frozen():
            add_alignment_forces(self._values["field_stiffness"], mesher.edge_length,
                                 mesher.scene().centre, mesher.field_sides(), state, rows)
        anchored = mesher.anchor_rows()
        if anchored is not None:
            arows, points, normals = anchored
            q = pos[arows]
            d = ((q - points) * normals).sum(axis=1)
            pull = -(self._values["anchor_stiffness"] * d)[:, None] * normals
            # along the sphere only: the radial spring keeps the radius
            radial = q - mesher.scene().centre
            radial /= np.linalg.norm(radial, axis=1, keepdims=True)
            pull -= (pull * radial).sum(axis=1)[:, None] * radial
            np.add.at(state.force, arows, pull)
        k = self._values["plane_stiffness"]
        if k <= 0:
            return
        points, normals, arcs, has_arc = mesher.plane_arrays()
        plane_forces(pos, rows, mesher.plane_node_rows(), mesher.scene().centre, points,
                     normals, arcs, has_arc, k, self._values["plane_reach"], state.force)


START_EDGES = 2.5  # the start's radius, at most, in target edge lengths


class QuadMesher(zora.Group, type_name="quadmesher.Mesher"):
    """The mesh agent: its topology (saved as node-index quads) and its rules."""

    renderer = "zora.apps.quadmesher.view:MeshQualityRenderer"  # how zora view draws it

    radius = zora.Property("float", 1.0, unit="m", min=0.01, max=100.0,
                           doc="current sphere radius")
    target_radius = zora.Property("float", 2.0, unit="m", min=0.01, max=100.0,
                                  doc="radius the sphere grows to")
    growth_rate = zora.Property("float", 0.1, unit="m/s", min=0.0, max=100.0,
                                doc="how fast the radius grows")
    edge_length = zora.Property("float", 0.4, unit="m", min=0.01, max=100.0,
                                doc="target edge length")
    split_ratio = zora.Property("float", 1.15, min=1.0, max=10.0,
                                doc="a node splits when its edges average this many targets")
    join_ratio = zora.Property("float", 0.55, min=0.0, max=1.0,
                               doc="a quad collapses when its short diagonal is this share "
                                   "of its long one")
    max_stretch = zora.Property("float", 3.0, min=1.0, max=100.0,
                                doc="edges pull at most as hard as an edge this many times "
                                    "its rest length: while the mesh is much coarser than "
                                    "the target, their rest length follows the mesh")
    check_every = zora.Property("float", 0.25, unit="s", min=0.0, max=100.0,
                                doc="how often the topology is checked")
    last_check = zora.Property("float", -1e9, unit="s", readonly=True,
                                doc="time of the last check")
    last_edit = zora.Property("float", 0.0, unit="s", readonly=True,
                               doc="time of the last topology edit")
    planes_after = zora.Property("float", 2.0, unit="s", min=0.0, max=1000.0,
                                 doc="the planes switch on this long after full size")
    full_size_at = zora.Property("float", -1.0, unit="s", readonly=True,
                                 doc="when the sphere reached its target radius (-1: not yet)")
    plane_stiffness = zora.Property("float", 40.0, unit="N/m", min=0.0,
                                    doc="pull of the magnetic planes once on")
    snap_time = zora.Property("float", 1.5, unit="s", min=0.0, max=100.0,
                              doc="the grammar waits this long after the paths are pulled "
                                  "onto the planes")
    edit_time = zora.Property("float", 12.0, unit="s", min=0.0, max=1e6,
                              doc="the grammar edits the topology for this long after the "
                                  "planes switch on, then the mesh only relaxes")
    calm_time = zora.Property("float", 4.0, unit="s", min=0.0, max=1000.0,
                              doc="settled once the topology did not change for this long")
    board_depth = zora.Property("float", 0.12, unit="m", min=0.001, max=10.0,
                                doc="depth of the frames' boards, inwards from the sphere")
    board_thickness = zora.Property("float", 0.02, unit="m", min=0.001, max=1.0,
                                    doc="thickness of the frames' boards")
    align_edges = zora.Property("bool", True,
                                doc="once the planes are on, pull the edge chains nearest "
                                    "the floor line and the openings' sides onto them")
    turn_cost = zora.Property("float", 5.0, min=0.0, max=100.0,
                              doc="extra cost, in edge lengths, of an aligned edge chain "
                                  "turning inside a quad")
    straighten_steps = zora.Property("bool", True,
                                     doc="turn the step edges of anchored chains so the "
                                         "chains run straight")
    step_reach = zora.Property("float", 1.5, min=0.0, max=5.0,
                               doc="a chain step is straightened if the nodes before and "
                                   "after it are at most this many edge lengths apart")
    move_dipoles = zora.Property("bool", True,
                                 doc="turn pairs of edges that move and cancel irregular "
                                     "nodes")
    dipole_reach = zora.Property("float", 2.4, min=1.0, max=5.0,
                                 doc="longest new edge (in edge lengths) a dipole move "
                                     "may make")
    chain_length_weight = zora.Property("float", 2.0, min=0.0, max=100.0,
                                        doc="how much a chain avoids edges that would be "
                                            "far from the edge length on their line")
    regularity_weight = zora.Property("float", 0.5, min=0.0, max=10.0,
                                      doc="how much a split prefers cuts that leave nodes "
                                          "with four faces over cuts across the pull")

    def __init__(self, name: str | None = None, faces: Any = None, **props: Any) -> None:
        super().__init__(name or "mesher", **props)
        self._saved_faces = None if faces is None else np.asarray(faces, dtype=np.int64)
        self._mesh: QuadMesh | None = None
        self._face_rows: tuple[Any, np.ndarray] | None = None
        self._scene = None
        # edge paths anchored to the magnetic planes: node ids and the plane of each
        self._anchor_nodes = np.zeros(0, dtype=np.int64)
        self._anchor_planes = np.zeros(0, dtype=np.int64)
        self._anchor_rows: tuple[Any, tuple] | None = None

    # -- structure ----------------------------------------------------------------------------

    @property
    def nodes(self) -> zora.ParticleGroup:
        return self.find("nodes")

    @property
    def mesh(self) -> QuadMesh:
        """The topology over the nodes' keys (built from the saved faces after a load)."""
        if self._mesh is None:
            keys = self.nodes.keys
            faces = self._saved_faces if self._saved_faces is not None else np.zeros((0, 4))
            self._mesh = QuadMesh(keys[faces.astype(np.int64)])
        return self._mesh

    def array_data(self) -> dict[str, np.ndarray]:
        return {"faces": self.nodes.indices_of(self.mesh.face_array()),
                "anchor_nodes": self.nodes.indices_of(self._anchor_nodes),
                "anchor_planes": self._anchor_planes.copy()}

    def load_array_data(self, arrays: dict[str, np.ndarray]) -> None:
        self._saved_faces = arrays["faces"]
        self._mesh = None
        nodes = arrays.get("anchor_nodes", np.zeros(0, dtype=np.int64)).astype(np.int64)
        planes = arrays.get("anchor_planes", np.zeros(0, dtype=np.int64)).astype(np.int64)
        if len(nodes) != len(planes) or (len(nodes) and nodes.min() < 0):
            raise ValueError("anchor arrays do not match")
        self._saved_anchors = nodes  # node indices; ids once the nodes are loaded
        self._anchor_planes = planes
        self._anchor_rows = None

    @property
    def _anchor_nodes(self) -> np.ndarray:
        """Keys of the anchored nodes (one per entry of ``_anchor_planes``)."""
        saved = self.__dict__.get("_saved_anchors")
        if saved is not None:
            keys = self.nodes.keys
            if len(saved) and saved.max() >= len(keys):
                raise ValueError("anchor arrays do not match the nodes")
            self._anchor_ids = keys[saved]
            self._saved_anchors = None
        return self._anchor_ids

    @_anchor_nodes.setter
    def _anchor_nodes(self, value: np.ndarray) -> None:
        self._anchor_ids = value
        self._saved_anchors = None

    # -- alignment ----------------------------------------------------------------------------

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

    def anchor_paths(self) -> None:
        """Choose, for the floor line and every side of every opening, the chain of mesh
        edges closest to it: the cheapest chain, where an edge costs more the farther its
        ends are from the plane (less if they were anchored to it before) and turning
        inside a quad costs ``turn_cost`` edge lengths. Its nodes are then pulled onto the
        plane, so those edges follow the line."""
        from zora.apps.quadmesher.metrics import plane_curve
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
        scene = self.scene()
        nodes_out: list[int] = []
        planes_out: list[int] = []
        for k, (_, point, normal, arc) in enumerate(self.planes()):
            d = np.abs((pos - point) @ normal)
            was = np.isin(ids, self._anchor_nodes[self._anchor_planes == k])
            marks = plane_curve(scene, point, normal, None, count=6) if arc is None else arc
            stops = [int(ids[np.argmin(np.linalg.norm(pos - m, axis=1))]) for m in marks]
            # a node another plane's path holds (but a shared corner) cannot lie on both
            taken = np.isin(ids, nodes_out) & ~np.isin(ids, stops)
            # a chain that runs past an opening's corner and back folds the corner quad
            if arc is not None:
                taken |= ~self.within_arc(pos, k) & ~np.isin(ids, stops)
            cost = d / h + np.where(was, 0.0, 0.25) + np.where(taken, 10.0, 0.0)
            w = length * (1.0 + 6.0 * (cost[ei[:, 0]] + cost[ei[:, 1]]))
            # an edge far from the edge length once on the plane is a bad board: its
            # length then, with both ends moved onto the plane along the sphere
            on = pos - np.outer((pos - point) @ normal, normal) - scene.centre
            on = scene.centre + on * (scene.radius / np.linalg.norm(on, axis=1))[:, None]
            snapped = np.linalg.norm(on[ei[:, 1]] - on[ei[:, 0]], axis=1) / h
            w += self._values["chain_length_weight"] * h * (snapped - 1.0) ** 2
            if arc is None:
                stops.append(stops[0])
            chain: list[int] = []
            for a, b in itertools.pairwise(stops):
                chain.extend(finder.chain(w, a, b, turn))
            for v in dict.fromkeys(chain):
                nodes_out.append(v)
                planes_out.append(k)
        self._anchor_nodes = np.array(nodes_out, dtype=np.int64)
        self._anchor_planes = np.array(planes_out, dtype=np.int64)
        self._anchor_rows = None

    def scene(self):
        if self._scene is None:
            self._scene = scene_from_dict(json.loads(self.model.find("scene").spec))
        return self._scene

    def planes(self) -> list:
        """The scene's magnetic planes (computed once per scene)."""
        return self._plane_cache()[1]

    def _plane_cache(self) -> tuple:
        cached = self.__dict__.get("_planes")
        if cached is None or cached[0] is not self.scene():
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
            cached = (self.scene(), planes, sides, field_sides, arrays)
            self._planes = cached
        return cached

    def plane_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The magnetic planes for ``shape.plane_forces``: points (P, 3), unit normals
        (P, 3), arc tests (P, 3, 2) and whether each plane has an arc (P,)."""
        return self._plane_cache()[4]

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
        return self._plane_cache()[3]

    def within_arc(self, points: np.ndarray, plane: int) -> np.ndarray:
        """Which points lie (seen from the centre) between the ends of plane number
        ``plane``'s arc; all of them for a plane without one (the floor)."""
        sides = self._plane_cache()[2][plane]
        if sides is None:
            return np.ones(len(points), dtype=bool)
        side = (points - self.scene().centre) @ sides
        return (side[:, 0] > 0) & (side[:, 1] > 0)

    def face_rows(self) -> np.ndarray | None:
        """(F, 4) body rows of the faces' nodes (cached per structure)."""
        world = self.model.world
        key = (world.bodies.version, id(self._mesh), len(self.mesh.faces), self._version)
        if self._face_rows is None or self._face_rows[0] != key:
            faces = self.mesh.face_array()
            rows = self.nodes.rows_of(faces) if faces.size else faces
            self._face_rows = (key, rows)
        return self._face_rows[1]

    def working_edge_length(self) -> float:
        """The rest length (m) the edges pull towards now: the target edge length, or,
        while the mesh is still far coarser than the target, the mesh's own spacing over
        ``max_stretch``.

        Why: edges that pull towards a length many times shorter than they are put the
        whole mesh under a tension that the sphere cannot hold. A stretched net on a
        sphere is in an unstable balance (like a rubber band on a ball, it slides off
        to one side): the mesh drifts into one part of the sphere, its quads shear, the
        joins fire and it collapses (to 2 faces at 0.12 m from the 1 m start, whose edges
        are ten targets long). Splits cannot outrun that: each check splits at most
        every other node. So the start is made at the target's scale (``quadmesher()``
        starts the sphere at most ``start_edges`` edge lengths in radius) and the
        stretch is capped here, a safety net that the shipped scenes never reach (their
        starts are 2.55 targets long or less). With the stretch capped the mesh stays
        spread over the sphere and the splits go on, by the target, until it is fine
        enough. Measured on the built-in pavilion at 0.12 m from the 1 m start: a cap of
        3 alone still collapsed (121 faces after 1,200 steps, then 2), 2.5 grew (3,633).
        """
        v = self._values
        faces = max(len(self.mesh.faces), 1)
        spacing = math.sqrt(4 * math.pi * v["radius"] ** 2 / faces)
        return max(v["edge_length"], spacing / v["max_stretch"])

    def _follow_working_length(self) -> None:
        """Set the edges' rest length to ``working_edge_length()`` when it has moved."""
        edges = self.find("edges")
        if not len(edges):
            return
        want = self.working_edge_length()
        have = float(edges.rest_lengths[0])
        if abs(want - have) > 1e-3 * want:
            edges.rest_lengths = np.full(len(edges), want)

    def rebuild_springs(self) -> None:
        """Edges and diagonals from the current topology (after edits)."""
        edges, diagonals = self.find("edges"), self.find("diagonals")
        mesh = self.mesh
        edges.set_pairs(self.nodes.indices_of(mesh.edges()))
        edges.rest_lengths = self.working_edge_length()
        faces = mesh.face_array()
        diag = np.concatenate([faces[:, [0, 2]], faces[:, [1, 3]]])
        diagonals.set_pairs(self.nodes.indices_of(diag),
                            rest_length=self.edge_length * math.sqrt(2))
        self._face_rows = None

    # -- rules --------------------------------------------------------------------------------

    def update(self, dt: float) -> None:
        self._check_not_degenerate()
        model = self.model
        v = self._values
        if v["radius"] < v["target_radius"]:
            self.radius = min(v["target_radius"], v["radius"] + v["growth_rate"] * dt)
            self.find("radial").rest_length = self.radius
        elif v["full_size_at"] < 0:
            self.set_property("full_size_at", model.time)
        shape = self.find("shape")
        planes_on = self.planes_on()
        # once the grammar stops, the anchored paths hold the alignment on their own
        frozen = self.frozen()
        wanted = v["plane_stiffness"] if planes_on and not frozen else 0.0
        if shape.plane_stiffness != wanted:
            shape.plane_stiffness = wanted
            if wanted and v["align_edges"]:
                self.anchor_paths()
                # the snap onto the planes stretches edges for a moment: let it pass
                # before the grammar judges them
                self.set_property("last_check", model.time + v["snap_time"])
        self._follow_working_length()
        self._shape_diagonals()
        if not frozen and model.time - v["last_check"] >= v["check_every"] - 1e-9:
            self.set_property("last_check", model.time)
            if self._edit_topology():
                self.set_property("last_edit", model.time)
                self.rebuild_springs()
                self._shape_diagonals()
                if planes_on and v["align_edges"]:
                    self.anchor_paths()

    def _check_not_degenerate(self) -> None:
        """Stop the run (``ModelDegenerate``) if the mesh cannot be the pavilion any more:
        fewer faces than the 12 it starts with, or, once the planes are on, under a third
        of the faces the sphere needs at the target edge length."""
        v = self._values
        faces = len(self.mesh.faces)
        expected = 4 * math.pi * v["target_radius"] ** 2 / v["edge_length"] ** 2
        reason = None
        if faces < 12:
            reason = f"the mesh collapsed to {faces} faces"
        elif self.planes_on() and faces < expected / 3:
            reason = (f"the mesh has {faces} faces where the sphere needs about "
                      f"{expected:.0f} at {v['edge_length']:g} m edges")
        if reason:
            step = self.model.step_count
            raise ModelDegenerate(f"step {step}: {self.path}: {reason}; the run stops "
                                  "(try a longer edge, a slower growth_rate or a smaller "
                                  "max_stretch)", step=step, component=self.path)

    def _check(self, name: str, value: Any) -> None:
        v = self._values
        if name in ("edge_length", "target_radius"):
            h = value if name == "edge_length" else v["edge_length"]
            r = value if name == "target_radius" else v["target_radius"]
            if not r / 50 <= h <= r:
                raise ValueError(f"{self.label}: edge_length {h:g} m must lie within "
                                 f"target_radius/50..target_radius ({r / 50:g}..{r:g} m)")
        if name == "edge_length" and value != v["edge_length"] and self.model is not None \
                and self.frozen():
            raise ValueError(f"{self.label}: edge_length cannot change now: the grammar "
                             f"stopped editing the mesh at t = "
                             f"{v['full_size_at'] + v['planes_after'] + v['edit_time']:g} s, "
                             f"so a new length would do nothing; build the model with it "
                             f"(--set edge_length={value:g}) or reset first")

    def planes_on(self) -> bool:
        """Whether the mesh is full size and the magnetic planes have switched on."""
        v = self._values
        return v["full_size_at"] >= 0 and \
            self.model.time - v["full_size_at"] >= v["planes_after"]

    def frozen(self) -> bool:
        """Whether the edit window is over: no more topology edits, the planes and the
        direction field let go, the anchored paths hold the alignment."""
        v = self._values
        return v["full_size_at"] >= 0 and \
            self.model.time - v["full_size_at"] - v["planes_after"] > v["edit_time"]

    def _shape_diagonals(self) -> None:
        """Diagonal rest lengths from the mean opposite edges: each quad tends to a rectangle."""
        rows = self.face_rows()
        rest = np.empty(2 * len(rows))
        diagonal_rest_lengths(self.model.world.bodies.col("pos"), rows, rest)
        self.find("diagonals").rest_lengths = rest

    def _edit_topology(self) -> bool:
        mesh = self.mesh
        world = self.model.world
        pos = world.bodies.col("pos")
        target = self._values["edge_length"]
        changed = False
        held = self._held_nodes()  # a node in the user's hand is not edited
        if len(self._anchor_nodes) and self._values["straighten_steps"]:
            changed |= self._straighten_steps(held)
        # joins: quads deformed beyond the threshold collapse along their short diagonal,
        # on the anchored chains too (the chains are chosen again after every edit)
        blocked: set[int] = set(held)
        for fid, f in self._untouched_faces(blocked):
            p = pos[self.nodes.rows_of(np.array(f))]
            d0, d1 = np.linalg.norm(p[2] - p[0]), np.linalg.norm(p[3] - p[1])
            if min(d0, d1) < self._values["join_ratio"] * max(d0, d1):
                k = 0 if d0 < d1 else 1
                kept = mesh.collapse(fid, k)
                if kept is not None:
                    a, c = kept
                    ra, rc = self.nodes.rows_of(np.array([a, c]))
                    pos[ra] = (pos[ra] + pos[rc]) / 2
                    self._drop_node(c)
                    blocked.update(f)
                    changed = True
        changed |= self._remove_doublets(held)
        changed |= self._regularise(pos, target, held)
        # splits: the most stretched nodes first, not two neighbours in one check
        ids = np.array(mesh.nodes(), dtype=np.int64)
        rows = self.nodes.rows_of(ids)
        edges = mesh.edges()
        er = self.nodes.rows_of(edges)
        length = np.linalg.norm(pos[er[:, 1]] - pos[er[:, 0]], axis=1)
        ei = positions_in(ids, edges)
        total = np.bincount(ei.ravel(), weights=np.repeat(length, 2), minlength=len(ids))
        count = np.bincount(ei.ravel(), minlength=len(ids))
        mean = total / np.maximum(count, 1)
        candidates = np.flatnonzero(mean > self._values["split_ratio"] * target)
        blocked = set(self._anchor_nodes.tolist()) | held
        for k in candidates[np.argsort(-mean[candidates], kind="stable")].tolist():
            v = int(ids[k])
            if v in blocked or mesh.valence(v) < 4:
                continue
            _, nbrs = mesh.fan(v)
            blocked.add(v)
            blocked.update(nbrs)
            self._split(v, rows[k], nbrs, pos)
            changed = True
        return changed

    def _straighten_steps(self, held: set[int]) -> bool:
        """Where an anchored chain x-b-c-y steps from one row of quads to the next (it
        turns at b one way and at c the other), turn the step edge b-c into x-y: the chain
        runs straight from x to y, and instead of two quads folded flat along the line the
        step leaves two pairs of valence 3 and 5 beside it."""
        mesh = self.mesh
        world = self.model.world
        pos = world.bodies.col("pos")
        h_len = self._values["edge_length"]
        changed = False
        anchored = self._anchor_nodes
        owner: dict[int, int] = {}
        for v, k in zip(anchored.tolist(), self._anchor_planes.tolist(), strict=True):
            owner[v] = -1 if owner.get(v, k) != k else k  # -1: on two planes' chains
        touched: set[int] = set(held)
        for k in np.unique(self._anchor_planes).tolist():
            chain = anchored[self._anchor_planes == k].tolist()
            if self.planes()[k][3] is None and len(chain) > 3:
                chain = chain + chain[:3]  # the floor line is closed
            for i in range(len(chain) - 3):
                x, b, c, y = chain[i:i + 4]
                if owner.get(b) != k or owner.get(c) != k or touched & {x, b, c, y}:
                    continue
                if not (mesh.has_edge(x, b) and mesh.has_edge(b, c) and mesh.has_edge(c, y)):
                    continue
                if not (mesh.is_corner(x, b, c) and mesh.is_corner(b, c, y)):
                    continue
                # a step the line has flattened: x and y about an edge apart (a chain
                # that only zigzags topologically would lose an edge's length)
                rx, ry = self.nodes.rows_of(np.array([x, y]))
                if np.linalg.norm(pos[rx] - pos[ry]) > self._values["step_reach"] * h_len:
                    continue
                h = mesh.hexagon(b, c)
                if h is None:
                    continue
                for turn in (0, 1):
                    if {h[1 + turn], h[4 + turn]} == {x, y} and \
                            mesh.rotate(b, c, turn) is not None:
                        touched.update(h)
                        changed = True
                        break
        return changed

    def _split(self, v: int, row: int, nbrs: list[int], pos: np.ndarray) -> None:
        """Split node v across its most stretched direction."""
        world = self.model.world
        mesh = self.mesh
        p = pos[row]
        nb = pos[self.nodes.rows_of(np.array(nbrs))] - p
        normal = (p - self.scene().centre) / np.linalg.norm(p - self.scene().centre)
        nb -= np.outer(nb @ normal, normal)
        stretch = sum(np.outer(u, u) * np.linalg.norm(u) for u in nb)
        _, vecs = np.linalg.eigh(stretch)
        pull = vecs[:, -1]
        k = len(nbrs)
        best, best_score = 0, np.inf
        for i in range(k):
            line = nb[(i + k // 2) % k] - nb[i]
            across = abs(line @ pull) / max(np.linalg.norm(line), 1e-12)
            # the two neighbours on the cut gain a face: good for valence 3, bad otherwise
            gain = sum(-1 if mesh.valence(n) == 3 else 1 for n in (nbrs[i], nbrs[(i + k // 2) % k]))
            score = across + self._values["regularity_weight"] * gain
            if score < best_score - 1e-12:
                best, best_score = i, score
        i = best
        j = (i + k // 2) % k
        side = np.cross(normal, nb[j] - nb[i])
        side /= max(np.linalg.norm(side), 1e-12)
        step = 0.25 * self.working_edge_length() * side
        new_index = self.nodes.append((p + step)[None],
                                      velocities=world.bodies.col("vel")[row][None])
        w = int(self.nodes.keys[new_index[0]])
        pos = world.bodies.col("pos")
        pos[self._row(v)] = p - step
        mesh.split(v, i, w)
        # the moved faces are on the w side: make sure w sits on their side
        moved = [f for f in mesh.faces_of(w)]
        others = {x for fid in moved for x in mesh.faces[fid]} - {v, w}
        towards = pos[self.nodes.rows_of(np.array(sorted(others)))].mean(axis=0) - p
        if towards @ side < 0:
            rv, rw = self._row(v), self._row(w)
            pos[[rv, rw]] = pos[[rw, rv]]

    def _untouched_faces(self, blocked: set[int]) -> Any:
        """Faces in id order that still exist and share no node with an edit made in this
        pass (``blocked`` grows as the caller edits)."""
        mesh = self.mesh
        for fid in sorted(mesh.faces):
            f = mesh.faces.get(fid)
            if f is not None and not blocked & set(f):
                yield fid, f

    def _regularise(self, pos: np.ndarray, target: float, held: set[int]) -> bool:
        """Collapse small quads whose collapse leaves fewer nodes without four faces
        (two opposite valence-3 nodes between two of valence five or more)."""
        mesh = self.mesh
        changed = False
        blocked: set[int] = set(held)

        def irregular(n: int) -> int:
            return abs(4 - n)

        for fid, f in self._untouched_faces(blocked):
            val = [mesh.valence(x) for x in f]
            for k in (0, 1):
                va, vb, vc, vd = (val[(k + m) % 4] for m in range(4))
                delta = (irregular(va + vc - 2) - irregular(va) - irregular(vc)
                         + irregular(vb - 1) - irregular(vb) + irregular(vd - 1) - irregular(vd))
                if delta > -3:
                    continue
                p = pos[self.nodes.rows_of(np.array(f))]
                if np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1).mean() > target:
                    continue
                kept = mesh.collapse(fid, k)
                if kept is not None:
                    ra, rc = self.nodes.rows_of(np.array(kept))
                    pos[ra] = (pos[ra] + pos[rc]) / 2
                    self._drop_node(kept[1])
                    blocked.update(f)
                    changed = True
                    break
        changed |= self._rotate_edges(pos, target, blocked)
        if self._values["move_dipoles"] and self.planes_on():
            changed |= self._move_dipoles(pos, target, blocked)
        return changed | self._remove_doublets(held)

    def _rotate_edges(self, pos: np.ndarray, target: float, blocked: set[int]) -> bool:
        """Turn edges whose turning leaves fewer nodes without four faces (a node of
        valence five or more next to one of three), if the new edge is not too long."""
        mesh = self.mesh
        changed = False
        # the chains' edges stay
        allowed = self._turn_allowed(set(self._anchor_nodes.tolist()), 1.6 * target, pos)
        for a, b in mesh.edges().tolist():
            va, vb = mesh.valence(a), mesh.valence(b)
            if va < 4 or vb < 4 or va + vb < 9 or blocked & {a, b}:
                continue
            h = mesh.hexagon(a, b)
            if h is None or blocked & set(h):
                continue
            best = None
            for turn in (0, 1):
                r = mesh.rotation_gain(a, b, turn)
                if r is None or r[0] > -2 or not allowed(a, b, *r[1]):
                    continue
                rc, re = self.nodes.rows_of(np.array(r[1]))
                length = float(np.linalg.norm(pos[rc] - pos[re]))
                if best is None or (r[0], length) < best[::2]:
                    best = (r[0], turn, length)
            if best is not None and mesh.rotate(a, b, best[1]) is not None:
                blocked.update(h)
                changed = True
        return changed

    def _turn_allowed(self, keep: set[int], longest: float, pos: np.ndarray) -> Any:
        """Which edge turns a-b -> c-e the rules may make: none that removes or makes an
        edge between two chain nodes (in ``keep``), none whose new edge is longer than
        ``longest`` (m)."""
        rows = self._row

        def allowed(a: int, b: int, c: int, e: int) -> bool:
            if (a in keep and b in keep) or (c in keep and e in keep):
                return False
            return float(np.linalg.norm(pos[rows(c)] - pos[rows(e)])) < longest

        return allowed

    def _move_dipoles(self, pos: np.ndarray, target: float, blocked: set[int]) -> bool:
        """Pairs of edge turns that leave fewer irregular nodes: the first moves a pair of
        valence 3 and 5 nodes without changing their number, the second then cancels it
        against another irregular node. The best pair in the mesh goes first; a new edge
        may be ``dipole_reach`` edge lengths long (across two squares side by side the
        other diagonals are sqrt(5) edges long)."""
        mesh = self.mesh
        allowed = self._turn_allowed(set(self._anchor_nodes.tolist()),
                                     self._values["dipole_reach"] * target, pos)
        changed = False
        for _ in range(8):
            best = mesh.best_rotation_pair(allowed, blocked)
            if best is None:
                break
            for a, b, turn in best[1:]:
                blocked.update(mesh.hexagon(a, b))
                mesh.rotate(a, b, turn)
            changed = True
        return changed

    def _row(self, key: int) -> int:
        """The body-table row of the node with ``key``."""
        return int(self.nodes.rows_of([key])[0])

    def _drop_node(self, node_id: int) -> None:
        self.nodes.remove_rows(self.nodes.indices_of([node_id]))

    def _held_nodes(self) -> set[int]:
        """Keys of the nodes being dragged (held) in the GUI."""
        keys = self.nodes.keys
        flags = self.model.world.bodies.col("flags")[self.nodes.rows_of(keys)]
        return set(keys[(flags & HELD) != 0].tolist())

    def _remove_doublets(self, held: set[int]) -> bool:
        mesh = self.mesh
        changed = False
        again = True
        while again:
            again = False
            for v in mesh.nodes():
                if v not in held and mesh.valence(v) == 2 and \
                        mesh.remove_doublet(v) is not None:
                    self._drop_node(v)
                    changed = again = True
        return changed

    def settled(self) -> bool:
        v = self._values
        return self.planes_on() and self.model.time - max(
            v["last_edit"], v["full_size_at"] + v["planes_after"]) >= v["calm_time"]

    def mesh_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Node positions (V, 3) in metres and quads (F, 4) as indices into them."""
        nodes = self.nodes
        return nodes.positions, nodes.indices_of(self.mesh.face_array())

    def metrics(self) -> dict[str, Any]:
        from zora.apps.quadmesher.metrics import measure

        return measure(self)

    def preview(self, ax: Any) -> None:
        """Draw the mesh from outside, faces shaded by their corner-angle deviation."""
        from matplotlib.collections import PolyCollection

        from zora.io.geometry import oblique, oblique_view

        pos, faces = self.mesh_geometry()
        p = pos[faces]
        view = oblique_view()
        normal = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
        front = normal @ view < 0
        depth = (p.mean(axis=1) @ view)[front]
        order = np.argsort(-depth)
        polys = oblique(p[front][order])
        ax.add_collection(PolyCollection(polys, facecolors="#d9c7a3", edgecolors="#5a4a2a",
                                         linewidths=0.5))
        ax.autoscale()


class Scene(zora.Component, type_name="quadmesher.Scene"):
    """The scene the mesh grows in, kept in the model (and its files) as JSON."""

    renderer = "zora.apps.quadmesher.view:SceneRenderer"  # how zora view draws it

    spec = zora.Property("str", "{}", doc="the scene in the JSON scene format")

    def __init__(self, spec: str = "{}", name: str | None = None, **props: Any) -> None:
        super().__init__(name or "scene", spec=spec, **props)

    def notes(self) -> list[str]:
        """Advice on the scene for the mesher's edge length (see ``scene.Scene.notes``)."""
        mesher = self.model.find("mesher") if self.model is not None else None
        if mesher is None:
            return scene_from_dict(json.loads(self.spec)).notes()
        return mesher.scene().notes(mesher.edge_length)


def quadmesher(scene: str = "", edge_length: float | None = None, seed: int = 0,
               dt: float = 0.01,
               start_radius: float = 1.0, start_edges: float = START_EDGES) -> zora.Model:
    """The QuadMesher pavilion: a quad mesh grows on a sphere and aligns with floor and
    windows.

    Args:
        scene: a scene file (JSON); empty for the built-in pavilion.
        edge_length: target edge length (m), radius/50 .. radius; None keeps the scene's.
        seed: seed of the model's random generator.
        dt: time step (s).
        start_radius: radius of the starting rhombic dodecahedron (m), at most.
        start_edges: the start's radius at most this many target edge lengths: a start
            far coarser than the target collapses (``QuadMesher.working_edge_length``).
    """
    from zora.apps.quadmesher.scene import pavilion, read

    sc = read(scene) if scene else pavilion()
    if edge_length is not None:
        if not sc.radius / 50 <= edge_length <= sc.radius:
            raise ValueError(f"edge_length must lie in {sc.radius / 50}..{sc.radius} m")
        sc.edge_length = edge_length
    model = zora.Model("quadmesher", dt=dt, seed=seed, tolerance=1e-5)
    model.add(Scene(sc.to_json()))
    # the start's edges are about its radius long: a start far coarser than the target
    # pulls the mesh together until it collapses (see QuadMesher.working_edge_length)
    if not 0 < start_edges <= 1000:
        raise ValueError("start_edges must lie in 0..1000")
    start = min(start_radius, sc.radius, start_edges * sc.edge_length)
    mesher = model.add(QuadMesher(radius=start, target_radius=sc.radius,
                                  edge_length=sc.edge_length))
    points, faces = rhombic_dodecahedron(start)
    centre = mesher.add(zora.Particle(position=sc.centre, fixed=True, name="centre"))
    nodes = mesher.add(zora.ParticleGroup("nodes", positions=points + sc.centre))
    mesher.add(zora.Spring(nodes, centre, stiffness=2000.0, damping=5.0, rest_length=start,
                           name="radial"))
    mesher.add(zora.SpringGroup("edges", nodes, pairs=np.zeros((0, 2)), stiffness=60.0,
                                damping=1.0))
    mesher.add(zora.SpringGroup("diagonals", nodes, pairs=np.zeros((0, 2)), stiffness=60.0,
                                damping=0.5))
    mesher.add(QuadShape())
    mesher.add(zora.ViscousDrag(nodes, coefficient=2.0, name="drag"))
    mesher._saved_faces = np.array(faces)
    mesher._mesh = None
    mesher.rebuild_springs()
    return model
