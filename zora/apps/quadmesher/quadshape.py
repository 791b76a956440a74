"""``QuadShape``: the per-quad forces of the mesh, as one per-instance relation.

Each step it adds the diagonal connections (a quad's diagonals' midpoints pulled
together: convex and as planar as possible), the direction field's pull (``field.py``)
while the grammar edits, the anchored chains' pull onto their planes, once the grammar
has stopped a barrier against folded corners (``shape.fold_forces``), and the magnetic
planes (``shape.plane_forces``). It reads the mesh and the planes from its parent
``QuadMesher``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import zora
from zora.apps.quadmesher.field import add_alignment_forces
from zora.apps.quadmesher.shape import fold_forces, plane_forces, quad_shape_forces
from zora.physics.stability import Stiffness
from zora.physics.world import State, World


class QuadShape(zora.Relation, type_name="quadmesher.QuadShape"):
    """Diagonal connections of every quad and the magnetic planes (a per-instance relation)."""

    per_instance = True
    connection_stiffness = zora.Property("float", 20.0, unit="N/m", min=0.0,
                                         doc="pull between the midpoints of a quad's diagonals")
    plane_stiffness = zora.Property("float", 0.0, unit="N/m", min=0.0,
                                    doc="pull of a magnetic plane on nodes near it (0: off)")
    plane_reach_edges = zora.Property("float", 0.625, min=0.0, max=10.0,
                                      doc="distance within which a plane acts, in edge "
                                          "lengths (a reach in metres pulled a band of "
                                          "several rows onto the line on a fine mesh)")
    anchor_stiffness = zora.Property("float", 6000.0, unit="N/m", min=0.0,
                                     doc="pull of a magnetic plane on the nodes of the edge "
                                         "path anchored to it")

    field_stiffness = zora.Property("float", 80.0, unit="N/m", min=0.0,
                                    doc="pull turning each edge towards the directions "
                                        "along and across the floor line and the "
                                        "openings' sides (0: off); while the sphere "
                                        "grows, in proportion to its radius")

    fold_stiffness = zora.Property("float", 1500.0, unit="N/m", min=0.0,
                                   doc="once the grammar has stopped, push a corner that "
                                       "comes within fold_gap_edges of the diagonal "
                                       "between its neighbours back out, so no quad "
                                       "settles folded (0: off)")
    fold_gap_edges = zora.Property("float", 0.1, min=0.0, max=0.5,
                                   doc="how close (in edge lengths) a corner may come to "
                                       "that diagonal")

    field_reach = zora.Property("choice", "edges", choices=("edges", "angle"),
                                doc="how far the field turns edges along an opening's "
                                    "side: two edge lengths at every size, pulling in "
                                    "proportion to the growing sphere (edges), or the "
                                    "angle two edges make on the full sphere, also while "
                                    "it grows, at full pull and weak where sides "
                                    "disagree (angle)")

    def __init__(self, name: str | None = None, **props: Any) -> None:
        super().__init__(name or "shape", **props)

    def stiffness_pairs(self, world: World) -> list[Stiffness]:
        """The pulls of the anchors onto their planes, of the fold barrier and of the
        magnetic planes (N/m), each towards a fixed place and counted on every node (any
        node may come to be anchored or near a fold); the diagonals' pull and the field
        are soft beside them."""
        rows = self._parent.face_rows()
        if rows is None or len(rows) == 0:
            return []
        v = self._values
        nodes = np.unique(rows)
        anchors = v["anchor_stiffness"] if self._parent.scene().planes() else 0.0
        return [Stiffness.grounded(nodes, k, self._uid)
                for k in (v["fold_stiffness"], v["plane_stiffness"], anchors) if k > 0]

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
                                 mesher.scene().centre, mesher.field_sides(), state, rows,
                                 mesher.radius / mesher.target_radius,
                                 keep_angle=self._values["field_reach"] == "angle")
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
        if self._values["fold_stiffness"] > 0 and mesher.frozen():
            fold_forces(pos, rows, mesher.scene().centre, self._values["fold_stiffness"],
                        self._values["fold_gap_edges"] * mesher.edge_length, state.force)
        k = self._values["plane_stiffness"]
        if k <= 0:
            return
        points, normals, arcs, has_arc = mesher.plane_arrays()
        plane_forces(pos, rows, mesher.plane_node_rows(), mesher.scene().centre, points,
                     normals, arcs, has_arc, k,
                     self._values["plane_reach_edges"] * mesher.edge_length, state.force)
