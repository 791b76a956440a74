"""The ``QuadMesher`` agent: the growing quad mesh's structure, growth and step.

The model (``build.py``): the centre (a fixed particle); nodes (a particle group, each
tied to the centre by one group-endpoint spring whose rest length is the current
radius); edges (springs at the working edge length); diagonals (springs whose rest length
follows the mesh's edge lengths, so each quad tends to a rectangle); ``QuadShape``
(``quadshape.py``: the diagonal connections, the direction field, the magnetic planes).

Each step the mesher grows the radius to its target, then switches the planes on, and
every ``check_every`` seconds edits the topology with the rules of ``rules.py`` (the
shape grammar of ``topology.py``). Alignment (``alignment.py``): while the mesh grows and
edits, every edge turns towards a cross field (``field.py``); once the planes are on the
cheapest edge chain near each line is anchored to its plane, and the rules clean up
along it. After ``edit_time`` the edits, the planes and the field stop and the anchored
chains hold the alignment while the physics comes to rest, the edges pulling towards
``rest_edge_ratio`` times the mesh's mean edge as the window closed (``rest_edge``).

The edge length has one home, ``QuadMesher.edge_length`` (the scene file only suggests
it); an edit is refused once the grammar has stopped, when it could change nothing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import zora
from zora.apps.quadmesher.alignment import Alignment
from zora.apps.quadmesher.rules import GrammarRules
from zora.apps.quadmesher.scene import check_edge_length
from zora.apps.quadmesher.shape import diagonal_rest_lengths
from zora.apps.quadmesher.topology import QuadMesh
from zora.apps.quadmesher.undone import UndoneSplits
from zora.core.errors import ModelDegenerate

#: the properties that save the mesher's memory of its recent splits (undone.py)
_UNDONE = ("recent_splits", "recent_split_times", "unsplit_nodes")
#: array properties with one row per row of another
_ROW_PARTNER = {"anchor_nodes": "anchor_planes", "anchor_planes": "anchor_nodes",
                "recent_splits": "recent_split_times", "recent_split_times": "recent_splits"}


class QuadMesher(GrammarRules, Alignment, zora.Group, type_name="quadmesher.Mesher"):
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
    growth = zora.Property("choice", "strips", choices=("strips", "nodes"), absent="nodes",
                           doc="how the mesh refines until the planes are on: strips "
                               "(whole strips of quads cut in two, from a cube: no node "
                               "without four faces but its eight corners) or nodes (single "
                               "nodes split, from the rhombic dodecahedron, the paper's)")
    split_ratio = zora.Property("float", 1.15, min=1.0, max=10.0,
                                doc="a node splits when its edges average this many targets")
    parity_stops = zora.Property(
        "bool", True, absent=False,
        doc="choose each opening's four corner nodes together by the mesh's two "
            "colours, so every side can get the chain count nearest its length: a "
            "chain between nodes of one colour has an even number of edges, of two "
            "colours an odd one. Off: the node nearest each corner (as files saved "
            "before it have)")
    floor_rows = zora.Property(
        "float", 1.0, min=0.0, max=100.0, absent=0.0,
        doc="weight of the rows between the floor's chain and an opening's corner within "
            "two edge lengths of the floor line, against the corner's distance from its "
            "node: the corner is chosen so that those rows round that distance (a "
            "window 1.6 edges above the floor gets two rows of 0.8, not one edge of 1.6 "
            "that no split can reach, both its ends anchored). 0: off, as files saved "
            "before it have")
    strips_to_mean_edge = zora.Property(
        "bool", True, absent=False,
        doc="growth by strips, once the sphere is at full size: in a check where no "
            "family of strips gains one by its own width, cut the widest strip still "
            "if that brings the mesh's mean edge nearer the target. A cube's families "
            "come in whole strips, and each family may stop just short of its next cut: "
            "the mesh then came out up to 6 % coarse, and node splits cannot refine a "
            "mesh that is coarse all over. Off: each family by its own width, as files "
            "saved before it were")
    strips_by_lines = zora.Property(
        "bool", True, absent=False,
        doc="with strips_to_mean_edge: cut only a strip that brings the lines' chain "
            "counts nearer their lengths (each strip that crosses a line gives its chain "
            "one edge), the one that brings them nearest; a strip that crosses no line "
            "refines only the field between the lines, whose chains keep their counts "
            "(the built-in at 0.35 m came out at CV 0.125, against 0.104 uncut). Off: "
            "the widest strip, as files saved before it were")
    split_against_mesh = zora.Property(
        "bool", True, absent=False,
        doc="once the planes are on, a node splits when its edges average split_ratio "
            "times the mesh's mean edge, where that is longer than the target: a mesh a "
            "little coarser than the target all over (its strips one short) cannot be "
            "refined node by node, each split's 3-5 pair cannot open and is joined again. "
            "Off: against the target alone, as files saved before it were")
    split_beside_chains = zora.Property(
        "bool", True,
        doc="split a node stretched along an anchored chain next to it too. Such a split "
            "cannot open (the chain's node count holds the row beside it at its "
            "spacing) and is joined at the next check, a cycle through the edit window "
            "that leaves the settled mesh's extra irregular nodes; off, those nodes are "
            "not split: a third fewer irregular nodes and better corners, but a "
            "slightly less even edge length, and the joins beside the chains are no "
            "longer made good (see docs/quadmesher-notes.md)")
    join_ratio = zora.Property("float", 0.55, min=0.0, max=1.0,
                               doc="a quad collapses when its short diagonal is this share "
                                   "of its long one")
    max_stretch = zora.Property("float", 3.0, min=1.0, max=100.0,
                                doc="edges pull at most as hard as an edge this many times "
                                    "its rest length: while the mesh is much coarser than "
                                    "the target, their rest length follows the mesh")
    rest_edge_ratio = zora.Property(
        "float", 1.05, min=0.0, max=2.0, absent=0.0,
        doc="once the edit window is over, the edges pull towards this many times the "
            "mesh's mean edge then (rest_edge): a little over 1 holds the edges in "
            "compression and evens their lengths out, at some cost in corner angles "
            "(see docs/quadmesher-notes.md). 0: towards the target edge length, as "
            "files saved before it were")
    rest_edge = zora.Property("float", 0.0, unit="m", min=0.0, readonly=True,
                              doc="the edges' rest length since the edit window closed "
                                  "(rest_edge_ratio times the mean edge then; 0: not "
                                  "yet, or the ratio is 0)")
    check_every = zora.Property("float", 0.25, unit="s", min=0.0, max=100.0,
                                doc="how often the topology is checked")
    last_check = zora.Property("float", -1e9, unit="s", readonly=True,
                                doc="time of the last check")
    last_edit = zora.Property("float", 0.0, unit="s", readonly=True,
                               doc="time of the last topology edit")
    planes_after = zora.Property("float", 2.0, unit="s", min=0.0, max=1000.0,
                                 doc="the planes switch on this long after full size")
    placed_turn = zora.Property("float", 0.0, unit="deg", readonly=True,
                                doc="the turn about the vertical quadmesher(place_corners"
                                    "=...) added to the start's to keep the mesh's "
                                    "valence-3 nodes off the openings (0: none)")
    full_size_at = zora.Property("float", -1.0, unit="s", readonly=True,
                                 doc="when the sphere reached its target radius (-1: not yet)")
    plane_stiffness = zora.Property("float", 40.0, unit="N/m", min=0.0,
                                    doc="pull of the magnetic planes once on")
    anchor_after = zora.Property(
        "float", 2.5, unit="s", min=0.0, max=1e6, absent=0.0,
        doc="the chains are chosen and pulled onto their lines this long after the "
            "planes switch on: the planes first draw the rows near them onto their "
            "lines, so the chains then lie 0.08 edge lengths from their lines on "
            "average instead of 0.25, and their snap shears the quads beside them "
            "less; or half-way through the edit window if that is shorter. 0: at "
            "once, as files saved before it have")
    snap_time = zora.Property("float", 1.5, unit="s", min=0.0, max=100.0,
                              doc="the grammar waits this long after the paths are pulled "
                                  "onto the planes")
    edit_time = zora.Property("float", 12.0, unit="s", min=0.0, max=1e6,
                              doc="the grammar edits the topology for this long after the "
                                  "planes switch on, then the mesh only relaxes")
    split_stop = zora.Property(
        "float", 1.0, unit="s", min=0.0, max=1e6, absent=0.0,
        doc="no node splits in this last part of the edit window, only joins and the "
            "other edits: a split beside a chain that cannot open is joined at the next "
            "check, and those standing when the window closed stayed as nodes without "
            "four faces (33 runs: 21 on average, 11 with 1 s; see docs/quadmesher-notes.md)")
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
    step_reach = zora.Property("float", 3.0, min=0.0, max=5.0,
                               doc="a chain step is straightened if the nodes before and "
                                   "after it are at most this many edge lengths apart")
    step_riser_angle = zora.Property(
        "float", 45.0, unit="deg", min=0.0, max=90.0, absent=0.0,
        doc="a chain step is straightened only once its step edge runs within this angle "
            "of the line (the plane has pulled it flat, or folded it back); 0: by "
            "step_reach alone, as files saved before it were (then 1.5: a flattened "
            "step spans about two edge lengths and was kept)")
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

    faces = zora.Property("array", dtype="int64", shape=(None, 4), min=0,
                          doc="the quads, four node indices each, counter-clockwise seen "
                              "from outside")
    anchor_nodes = zora.Property("array", dtype="int64", shape=(None,), min=0,
                                 doc="the nodes of the chains anchored to the planes "
                                     "(indices; set with anchor_planes)")
    anchor_planes = zora.Property("array", dtype="int64", shape=(None,), min=0,
                                  doc="the plane each anchored node is held on")
    split_undo_time = zora.Property(
        "float", 0.5, unit="s", min=0.0, max=1e6, absent=0.0,
        doc="once the planes are on, a node whose split a join undoes within this long "
            "is not split again (a split that cannot open was otherwise made and joined "
            "every half second to the end of the edit window; see undone.py). 0: split "
            "again, as files saved before it were")
    recent_splits = zora.Property("array", dtype="int64", shape=(None, 2), min=0,
                                  doc="the node pairs split in the last split_undo_time "
                                      "(indices; set with recent_split_times)")
    recent_split_times = zora.Property("array", dtype="float64", shape=(None,), unit="s",
                                       doc="when each of recent_splits was made")
    unsplit_nodes = zora.Property("array", dtype="int64", shape=(None,), min=0,
                                  doc="the nodes whose split a join undid: not split "
                                      "again (indices)")

    def __init__(self, name: str | None = None, faces: Any = None, **props: Any) -> None:
        self._saved_faces: np.ndarray | None = None
        self._mesh: QuadMesh | None = None
        self._face_rows: tuple[Any, np.ndarray] | None = None
        self._scene = None
        # edge paths anchored to the magnetic planes: node keys and the plane of each
        self._anchor_nodes = np.zeros(0, dtype=np.int64)
        self._anchor_planes = np.zeros(0, dtype=np.int64)
        self._anchor_rows: tuple[Any, tuple] | None = None
        self._undone_splits = UndoneSplits()
        self._saved_undone: dict[str, np.ndarray] = {}  # node indices until the nodes are there
        super().__init__(name or "mesher", **props)
        if faces is not None:
            self.set_property("faces", faces)

    # -- structure ----------------------------------------------------------------------------

    @property
    def nodes(self) -> zora.ParticleGroup:
        """The mesh's nodes (the member called "nodes", remembered while it is one)."""
        nodes = self.__dict__.get("_nodes")
        if nodes is None or nodes.parent is not self:
            nodes = self._nodes = self.find("nodes")
        return nodes

    @property
    def mesh(self) -> QuadMesh:
        """The topology over the nodes' keys (built from the saved faces after a load)."""
        if self._mesh is None:
            keys = self.nodes.keys
            faces = self._saved_faces if self._saved_faces is not None else np.zeros((0, 4))
            self._mesh = QuadMesh(keys[faces.astype(np.int64)])
        return self._mesh

    def _prop_get(self, prop: zora.Property) -> Any:
        # node indices: as saved until the nodes are there (a file's nodes come after it)
        if prop.name == "faces":
            if self._mesh is None and self._saved_faces is not None:
                return self._saved_faces.copy()
            if self.nodes is None:
                return np.zeros((0, 4), np.int64)
            return self.nodes.indices_of(self.mesh.face_array())
        if prop.name == "anchor_nodes":
            if self._saved_anchors is not None:
                return self._saved_anchors.copy()
            if self.nodes is None:
                return np.zeros(0, np.int64)
            return self.nodes.indices_of(self._anchor_nodes)
        if prop.name == "anchor_planes":
            return self._anchor_planes.copy()
        if prop.name in _UNDONE:
            if prop.name in self._saved_undone:
                return self._saved_undone[prop.name].copy()
            undone = self.undone_splits
            if prop.name == "recent_split_times":
                return undone.times()
            keys = undone.pairs() if prop.name == "recent_splits" else undone.marked_nodes()
            return self.nodes.indices_of(keys) if self.nodes is not None else keys
        return super()._prop_get(prop)

    def _prop_set(self, prop: zora.Property, value: Any) -> None:
        if prop.name == "faces":  # node indices; keys once the nodes are there
            self._saved_faces = value.reshape(-1, 4)
            self._mesh = None
        elif prop.name == "anchor_nodes":
            self._saved_anchors = value.reshape(-1)  # node indices until the nodes are there
            self._anchor_rows = None
        elif prop.name == "anchor_planes":
            self._anchor_planes = value.reshape(-1)
            self._anchor_rows = None
        elif prop.name in _UNDONE:
            if not self._saved_undone:  # the others as they are now
                self._saved_undone = {n: self._prop_get(self.properties()[n])
                                      for n in _UNDONE}
            self._saved_undone[prop.name] = value
        else:
            super()._prop_set(prop, value)

    @property
    def _anchor_nodes(self) -> np.ndarray:
        """Keys of the anchored nodes (one per entry of ``_anchor_planes``)."""
        saved = self._saved_anchors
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

    @property
    def undone_splits(self) -> UndoneSplits:
        """The recent splits and the nodes whose split a join undid (node keys)."""
        saved = self._saved_undone
        if saved:
            keys = self.nodes.keys
            pairs, marked = saved["recent_splits"].reshape(-1, 2), saved["unsplit_nodes"]
            if max(int(pairs.max(initial=-1)), int(marked.max(initial=-1))) >= len(keys):
                raise ValueError("recent_splits or unsplit_nodes do not match the nodes")
            self._undone_splits = UndoneSplits.from_keys(
                keys[pairs], saved["recent_split_times"].reshape(-1), keys[marked])
            self._saved_undone = {}
        return self._undone_splits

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
        ``max_stretch``; once the edit window is over, ``rest_edge``.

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
        if v["rest_edge"] > 0:  # the edit window is over: see rest_edge_ratio
            return v["rest_edge"]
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
        _, first, count = np.unique(diag, axis=0, return_index=True, return_counts=True)
        if (count > 1).any():  # two quads folded onto one another share a diagonal
            a, b = diag[first[np.argmax(count > 1)]]
            self._degenerate(f"two quads share the diagonal between nodes {a} and {b}")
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
        # the chains once the planes have been on for anchor_after (s), or for half the
        # edit window if that is shorter
        if wanted and v["align_edges"] and not len(self._anchor_nodes) \
                and model.time - v["full_size_at"] - v["planes_after"] >= \
                min(v["anchor_after"], v["edit_time"] / 2):
            self.anchor_paths()
            # the snap onto the planes stretches edges for a moment: let it pass
            # before the grammar judges them
            self.set_property("last_check", model.time + v["snap_time"])
        if frozen and v["rest_edge_ratio"] > 0 and v["rest_edge"] == 0:
            # the edge springs are the mesh's edges (rebuild_springs)
            mean = float(self.find("edges").lengths.mean())
            self.set_property("rest_edge", v["rest_edge_ratio"] * mean)
        self._follow_working_length()
        self._shape_diagonals()
        if not frozen and model.time - v["last_check"] >= v["check_every"] - 1e-9:
            self.set_property("last_check", model.time)
            if self._edit_topology():
                self.set_property("last_edit", model.time)
                self.rebuild_springs()
                self._shape_diagonals()
                if len(self._anchor_nodes) and v["align_edges"]:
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
            self._degenerate(reason)

    def _degenerate(self, reason: str) -> None:
        step = self.model.step_count
        raise ModelDegenerate(f"step {step}: {self.path}: {reason}; the run stops (try a "
                              "longer edge, a slower growth_rate, a smaller max_stretch or, "
                              "with many openings, shape.field_reach=angle or a smaller "
                              "shape.field_stiffness)",
                              step=step, component=self.path)

    def _check(self, name: str, value: Any) -> None:
        v = self._values
        if name in ("faces", "anchor_nodes", "recent_splits", "unsplit_nodes") and \
                value is not None and len(value):
            nodes = self.nodes
            if nodes is not None and int(value.max()) >= len(nodes):
                raise ValueError(f"{self.label}.{name}: node index {int(value.max())} is "
                                 f"beyond its {len(nodes)} nodes")
        if name in _ROW_PARTNER and value is not None:
            other = self.get_property(_ROW_PARTNER[name])
            if len(value) != len(other):
                raise ValueError(f"{self.label}: {len(value)} {name.replace('_', ' ')} but "
                                 f"{len(other)} of the other (set both at once)")
        if name in ("edge_length", "target_radius"):
            try:
                check_edge_length(value if name == "edge_length" else v["edge_length"],
                                  value if name == "target_radius" else v["target_radius"])
            except ValueError as exc:
                raise ValueError(f"{self.label}: {exc}") from None
        if name == "edge_length" and value != v["edge_length"] and self.model is not None \
                and self.frozen():
            raise ValueError(f"{self.label}: edge_length cannot change now: the grammar "
                             f"stopped editing the mesh at t = "
                             f"{v['full_size_at'] + v['planes_after'] + v['edit_time']:g} s, "
                             f"so a new length would do nothing; build the model with it "
                             f"(--set edge_length={value:g}) or reset first")

    def phase(self) -> str:
        """growing, then waiting for the planes, aligning (the grammar edits along them),
        relaxing (edits over, the physics comes to rest), settled."""
        v = self._values
        if v["full_size_at"] < 0:
            return "growing"
        if not self.planes_on():
            return "waiting for the planes"
        if not self.frozen():
            return "aligning"
        return "settled" if self.settled() else "relaxing"

    def planes_on(self) -> bool:
        """Whether the mesh is full size and the magnetic planes have switched on."""
        v = self._values
        return v["full_size_at"] >= 0 and \
            self.model.time - v["full_size_at"] >= v["planes_after"]

    def edit_time_left(self) -> float:
        """Seconds of the edit window still to come (inf before full size; below 0 once
        it is over)."""
        v = self._values
        if v["full_size_at"] < 0:
            return math.inf
        return v["edit_time"] - (self.model.time - v["full_size_at"] - v["planes_after"])

    def frozen(self) -> bool:
        """Whether the edit window is over: no more topology edits, the planes and the
        direction field let go, the anchored paths hold the alignment."""
        return self.edit_time_left() < 0

    def _shape_diagonals(self) -> None:
        """Diagonal rest lengths from the mean opposite edges: each quad tends to a rectangle."""
        rows = self.face_rows()
        rest = np.empty(2 * len(rows))
        diagonal_rest_lengths(self.model.world.bodies.col("pos"), rows, rest)
        self.find("diagonals").rest_lengths = rest

    def settled(self) -> bool:
        """The edit window is over (so the planes and the field have let go and the fold
        barrier acts) and nothing was edited for ``calm_time``. (A mesh whose edits
        calmed before the window closed used to count as settled there, still held by
        the planes and without the barrier: the lantern stopped so, and a four-window
        scene with two quads folded along the floor line.)"""
        v = self._values
        return self.frozen() and self.model.time - max(
            v["last_edit"], v["full_size_at"] + v["planes_after"]) >= v["calm_time"]

    def mesh_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Node positions (V, 3) in metres and quads (F, 4) as indices into them."""
        nodes, mesh = self.nodes, self.mesh
        keys = nodes.keys.base  # a new array whenever nodes come or go
        cached = self.__dict__.get("_geometry_faces")  # (mesh, its version, keys, faces)
        if cached is None or cached[0] is not mesh or cached[1] != mesh.version or \
                cached[2] is not keys:
            cached = (mesh, mesh.version, keys, nodes.indices_of(mesh.face_array()))
            self._geometry_faces = cached
        return nodes.positions, cached[3].copy()

    def metrics(self) -> dict[str, Any]:
        from zora.apps.quadmesher.metrics import measure

        return measure(self)

    def targets(self) -> list[zora.Target]:
        """Even, square quads along every line: edge CV <= 0.12, corners 5.9 deg off
        square at most on average, the mean edge within 5 % of the target, the floor and
        every opening followed, no folded quad (its frame could not be built)."""
        h = self._values["edge_length"]
        return [zora.Target("edge_length_cv", "max", 0.12),
                zora.Target("angle_deviation_mean_deg", "max", 5.9),
                zora.Target("edge_length_mean_m", "min", 0.95 * h),
                zora.Target("edge_length_mean_m", "max", 1.05 * h),
                zora.Target("floor_alignment", "min", 1.0),
                zora.Target("opening_alignment_min", "min", 1.0),
                zora.Target("folded_quads", "max", 0)]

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
