"""What a model looks like to CAD: points, lines and meshes per layer.

Every exporter draws from this one extraction. Layers follow the model tree: a bulk group
(``ParticleGroup``, ``SpringGroup``) is a layer of its own; single bodies and relations
are drawn on their parent group's layer. Blocks become box meshes, planes quads.
Application components add their own meshes by defining
``mesh_geometry() -> (vertices, faces)`` (vertices (V, 3) in metres, faces vertex-index
tuples).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from zora.core.component import Component
from zora.core.hooks import MeshSource
from zora.model import Model
from zora.physics.bodies import Block, Body, ParticleGroup, Plane, RigidBody
from zora.physics.relations import LocalRelation
from zora.physics.springs import SpringGroup


@dataclass
class Mesh:
    """A polygon mesh: vertices (V, 3) in metres and faces as vertex-index tuples.

    A mesh with a ``name`` is one object a CAD user picks (a board, a column): it is
    written as a named object, group or block, with ``attributes`` as its user text.
    """

    vertices: np.ndarray
    faces: list[tuple[int, ...]]
    name: str | None = None
    attributes: dict[str, str] = field(default_factory=dict)


@dataclass
class Layer:
    """Geometry of one group: points (P, 3), line segments (L, 2, 3), meshes; drawn in
    ``color`` (RGB, 0-255), or one picked from the layer's place if None."""

    name: str
    color: tuple[int, int, int] | None = None
    points: list[np.ndarray] = field(default_factory=list)
    lines: list[np.ndarray] = field(default_factory=list)
    meshes: list[Mesh] = field(default_factory=list)

    def point_array(self) -> np.ndarray:
        return np.concatenate(self.points) if self.points else np.zeros((0, 3))

    def line_array(self) -> np.ndarray:
        return np.concatenate(self.lines) if self.lines else np.zeros((0, 2, 3))

    def empty(self) -> bool:
        return not (self.points or self.lines or self.meshes)


# distinct, print-safe layer colours (RGB), used in turn where a layer names none
PALETTE = ((31, 119, 180), (214, 39, 40), (44, 160, 44), (255, 127, 14), (148, 103, 189),
           (140, 86, 75), (227, 119, 194), (23, 190, 207), (188, 189, 34), (127, 127, 127))


def layer_colors(layers: list[Layer]) -> list[tuple[int, int, int]]:
    """The colour of each layer: its own, else the next unused one of ``PALETTE``."""
    used = {lay.color for lay in layers if lay.color is not None}
    free = [c for c in PALETTE if c not in used] or list(PALETTE)
    out, k = [], 0
    for lay in layers:
        if lay.color is not None:
            out.append(lay.color)
        else:
            out.append(free[k % len(free)])
            k += 1
    return out


_BOX_FACES = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6),
              (3, 0, 4, 7)]


def box_mesh(body: RigidBody) -> Mesh:
    """The eight corners and six quads of a block (or the one quad of a plane)."""
    sx, sy, sz = np.asarray(body.size) / 2
    if isinstance(body, Plane):
        local = np.array([[-sx, -sy, 0], [sx, -sy, 0], [sx, sy, 0], [-sx, sy, 0]])
        return Mesh(np.array([body.to_world(c) for c in local]), [(0, 1, 2, 3)])
    local = np.array([[x, y, z] for z in (-sz, sz) for x, y in
                      ((-sx, -sy), (sx, -sy), (sx, sy), (-sx, sy))])
    return Mesh(np.array([body.to_world(c) for c in local]), list(_BOX_FACES))


def spring_segments(group: SpringGroup) -> np.ndarray:
    """(L, 2, 3) end points (m) of a spring group between particles of a ParticleGroup."""
    return segments_between(group.nodes.positions, group.pairs)


def segments_between(positions: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(L, 2, 3) end points (m) of the segments joining rows ``pairs`` (L, 2) of
    ``positions`` (N, 3)."""
    return np.stack([positions[pairs[:, 0]], positions[pairs[:, 1]]], axis=1)


def oblique_view() -> np.ndarray:
    """The unit direction an oblique picture looks along: from the south-west, 30 degrees
    above the horizon (sweep previews)."""
    az, el = np.radians(-50.0), np.radians(30.0)
    return np.array([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), -np.sin(el)])


def oblique(points: np.ndarray) -> np.ndarray:
    """x, y, z (m) -> picture-plane coordinates (m) of the oblique view (``oblique_view``)."""
    az, el = np.radians(-50.0), np.radians(30.0)
    x = points[..., 0] * np.cos(az) - points[..., 1] * np.sin(az)
    depth = points[..., 0] * np.sin(az) + points[..., 1] * np.cos(az)
    y = points[..., 2] * np.cos(el) + depth * np.sin(el)
    return np.stack([x, y], axis=-1)


def relation_segments(relation: LocalRelation) -> np.ndarray:
    """(L, 2, 3) anchor points (m) of every pair of a local relation (springs, magnets)."""
    return relation.segments()


def _layer_name(component: Component) -> str:
    if isinstance(component, ParticleGroup | SpringGroup):
        return component.name
    parent = component.parent
    return parent.name if parent is not None else component.name


def extract(model: Model) -> list[Layer]:
    """The model's geometry, layer by layer, in tree order."""
    layers: dict[str, Layer] = {}

    def layer(name: str) -> Layer:
        if name not in layers:
            layers[name] = Layer(name)
        return layers[name]

    for node in model.walk():
        mesh = node.mesh_geometry if isinstance(node, MeshSource) else None
        if node is not model and callable(mesh):
            vertices, faces = mesh()
            layer(node.name).meshes.append(Mesh(np.asarray(vertices, float),
                                                [tuple(int(i) for i in f) for f in faces]))
        if isinstance(node, ParticleGroup):
            layer(node.name).points.append(node.positions)
        elif isinstance(node, Block | Plane):
            layer(_layer_name(node)).meshes.append(box_mesh(node))
        elif isinstance(node, Body):
            layer(_layer_name(node)).points.append(node.position.reshape(1, 3))
        elif isinstance(node, SpringGroup):
            if len(node) and isinstance(node.nodes, ParticleGroup):
                layer(node.name).lines.append(spring_segments(node))
        elif isinstance(node, LocalRelation) and len(node):
            layer(_layer_name(node)).lines.append(relation_segments(node))
    return [lay for lay in layers.values() if not lay.empty()]
