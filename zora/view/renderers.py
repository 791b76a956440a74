"""Default 3D renderers, one per component class, and how a model's renderers are found.

A renderer draws one component - usually a whole group, as one batched scene object - and
keeps it current: ``read()`` copies what it needs from the model (under the session lock,
so it must be quick), ``draw(state)`` sends it to the browser (outside the lock).

Which renderer draws a component: a class may name its own with a class attribute
``renderer = "package.module:RendererClass"`` (a string, so headless runs import no GUI
code); a renderer with ``covers = True`` draws the component's whole subtree itself.
Otherwise the defaults apply: a ``ParticleGroup`` is a batch of small boxes, a
``SpringGroup`` a set of lines, a group's single particles one batch of boxes and its
single local relations (springs, magnets) one set of lines, a ``Block`` a box, a ``Plane``
a quad, and a component with ``mesh_geometry()`` its mesh.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np

from zora.core.component import Component
from zora.core.group import Group
from zora.core.hooks import MeshSource
from zora.io.geometry import relation_segments, segments_between
from zora.physics.bodies import Block, Body, Particle, ParticleGroup, Plane
from zora.physics.relations import LocalRelation
from zora.physics.springs import SpringGroup
from zora.physics.world import FIXED, HELD

PARTICLE = (40, 60, 90)
FIXED_COLOR = (200, 50, 40)
HELD_COLOR = (240, 150, 20)
LINE = (110, 120, 140)
SOLID = (200, 185, 150)

# a unit cube (edge 1 m) as triangles, for batched boxes
CUBE_VERTICES = np.array([[x, y, z] for z in (-0.5, 0.5) for y in (-0.5, 0.5)
                          for x in (-0.5, 0.5)], dtype=np.float32)
CUBE_FACES = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                       [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]],
                      dtype=np.uint32)


def scene_name(component: Component, suffix: str = "") -> str:
    """A scene-tree name for a component: its uid and a readable tail."""
    tail = re.sub(r"[^A-Za-z0-9_.-]+", "_", component.name)[:40]
    return f"/zora/{component.uid}-{tail}{suffix}"


def triangles(faces: Any) -> np.ndarray:
    """Polygons (F, k) or a list of index tuples, fanned into triangles (T, 3)."""
    out = []
    for f in faces:
        f = [int(i) for i in f]
        out.extend((f[0], f[i], f[i + 1]) for i in range(1, len(f) - 1))
    return np.array(out, dtype=np.uint32).reshape(-1, 3)


class Renderer:
    """Draws one component in the 3D view and keeps it current.

    Args:
        component: what to draw.
        scene: the viser scene API to draw into.
        size: a length (m) for marks without a size of their own (particles).

    Subclasses that can be picked set ``handle`` to a clickable scene node and implement
    ``pick(instance)`` (the component an instance stands for) and ``drag_bodies(instance)``
    (the body ids a drag of that instance holds). ``drag_plane`` is ``"view"`` (drag in
    the plane facing the camera) or ``"horizontal"`` (drag on the ground plane).
    """

    covers: ClassVar[bool] = False
    draggable: ClassVar[bool] = False
    drag_plane: ClassVar[str] = "view"

    def __init__(self, component: Component, scene: Any, size: float) -> None:
        self.component = component
        self.scene = scene
        self.size = size
        self.handle: Any = None
        self.label = f"{component.name} ({type(component).__name__})"
        self.visible = True

    def read(self) -> Any:
        """What ``draw`` needs, copied from the model (called under the session lock)."""
        return None

    def draw(self, state: Any) -> None:
        """Bring the scene objects up to date with ``state``."""

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        """What each colour this renderer draws means: (rgb, text) pairs."""
        return []

    def nodes(self) -> list[Any]:
        """Every scene node this renderer made (for hiding and removal)."""
        return [self.handle] if self.handle is not None else []

    def set_visible(self, visible: bool) -> None:
        self.visible = visible
        for node in self.nodes():
            node.visible = visible

    def remove(self) -> None:
        for node in self.nodes():
            node.remove()

    def pick(self, instance: int | None) -> Component | None:
        return None

    def drag_bodies(self, instance: int | None) -> np.ndarray | None:
        return None

    def positions_of(self, body_ids: np.ndarray) -> np.ndarray:
        """Current positions (m) of bodies (under the session lock)."""
        world = self.component.model.world
        return world.bodies.col("pos")[world.bodies.rows(body_ids)].copy()

    def drawn_positions_of(self, body_ids: np.ndarray) -> np.ndarray:
        """Where bodies were in the last frame drawn (m): what the user sees and grabs.
        Renderers that do not keep their frame give the current positions."""
        return self.positions_of(body_ids)


class BatchedBoxes:
    """One batched scene object of small boxes whose count may change between frames."""

    def __init__(self, scene: Any, name: str, size: float) -> None:
        self.scene = scene
        self.name = name
        self.size = size
        self.handle: Any = None
        self._count = -1
        self._sent: dict[str, np.ndarray] = {}
        self.on_create: list[Any] = []

    def draw(self, positions: np.ndarray, colors: np.ndarray, scales: np.ndarray | None = None,
             wxyzs: np.ndarray | None = None, vertices: np.ndarray = CUBE_VERTICES,
             faces: np.ndarray = CUBE_FACES, visible: bool = True) -> None:
        n = len(positions)
        pos = np.ascontiguousarray(positions, dtype=np.float32)
        if scales is None:
            scales = np.full(n, self.size, dtype=np.float32)
        if wxyzs is None:
            wxyzs = np.tile(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32), (n, 1))
        if n != self._count or self.handle is None:
            if self.handle is not None:
                self.handle.remove()
            self.handle = self.scene.add_batched_meshes_simple(
                self.name, vertices, faces, batched_wxyzs=wxyzs, batched_positions=pos,
                batched_scales=scales, batched_colors=colors, lod="off", visible=visible,
                cast_shadow=False, receive_shadow=False)
            self._count = n
            self._sent = {"batched_scales": np.asarray(scales, dtype=np.float32),
                          "batched_wxyzs": np.asarray(wxyzs, dtype=np.float32),
                          "batched_colors": np.asarray(colors, dtype=np.uint8)}
            for callback in self.on_create:
                callback(self.handle)
            return
        self.handle.batched_positions = pos
        # the rest only when it changed: each assignment is a message to every browser
        for key, value in (("batched_scales", np.asarray(scales, dtype=np.float32)),
                           ("batched_wxyzs", np.asarray(wxyzs, dtype=np.float32)),
                           ("batched_colors", np.asarray(colors, dtype=np.uint8))):
            if not np.array_equal(self._sent.get(key), value):
                setattr(self.handle, key, value)
                self._sent[key] = value


def flag_colors(flags: np.ndarray, base: tuple[int, int, int] = PARTICLE) -> np.ndarray:
    """Per-body colours: fixed bodies red, held (dragged) bodies orange."""
    colors = np.empty((len(flags), 3), dtype=np.uint8)
    colors[:] = base
    colors[(flags & FIXED) != 0] = FIXED_COLOR
    colors[(flags & HELD) != 0] = HELD_COLOR
    return colors


class BodyMarks(Renderer):
    """Bodies as small boxes, one batched object; any of them can be picked and dragged.

    ``body_ids()`` gives the drawn bodies' ids, in instance order.
    """

    draggable = True

    def __init__(self, component: Component, scene: Any, size: float) -> None:
        super().__init__(component, scene, size)
        self.boxes = BatchedBoxes(scene, scene_name(component, "/bodies"), size)
        self.boxes.on_create.append(self._created)
        self._ids = np.zeros(0, dtype=np.int64)
        self._drawn = np.zeros((0, 3))

    def _created(self, handle: Any) -> None:
        self.handle = handle

    def body_ids(self) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__} must implement body_ids")

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        return [(PARTICLE, "free"), (FIXED_COLOR, "fixed"), (HELD_COLOR, "held (dragged)")]

    def read(self) -> Any:
        ids = self.body_ids()
        b = self.component.model.world.bodies
        rows = b.rows(ids)
        return ids, b.col("pos")[rows].copy(), b.col("flags")[rows].copy()

    def draw(self, state: Any) -> None:
        ids, pos, flags = state
        self._ids, self._drawn = ids, pos
        self.boxes.draw(pos, flag_colors(flags), visible=self.visible)

    def drawn_positions_of(self, body_ids: np.ndarray) -> np.ndarray:
        order = np.argsort(self._ids)
        at = np.searchsorted(self._ids, body_ids, sorter=order)
        at = np.minimum(at, max(len(order) - 1, 0))
        if len(order) == 0 or not np.array_equal(self._ids[order[at]], body_ids):
            return self.positions_of(body_ids)  # not all drawn: where they are now
        return self._drawn[order[at]].copy()

    def drag_bodies(self, instance: int | None) -> np.ndarray | None:
        if instance is None or not 0 <= instance < len(self._ids):
            return None
        return self._ids[instance: instance + 1]


class ParticlesRenderer(BodyMarks):
    """A ``ParticleGroup``: every particle a small box."""

    def body_ids(self) -> np.ndarray:
        return self.component.body_ids()

    def pick(self, instance: int | None) -> Component | None:
        group = self.component
        if instance is None or not 0 <= instance < len(group):
            return None
        return group[instance]


class MemberBodiesRenderer(BodyMarks):
    """A group's own single particles (not those of groups below it), as one batch."""

    def _members(self) -> list[Body]:
        return [m for m in self.component.members if isinstance(m, Particle)]

    def body_ids(self) -> np.ndarray:
        return np.array([m.id for m in self._members()], dtype=np.int64)

    def pick(self, instance: int | None) -> Component | None:
        members = self._members()
        if instance is None or not 0 <= instance < len(members):
            return None
        return members[instance]


class Lines(Renderer):
    """Line segments (L, 2, 3) in metres, re-sent every frame (or, if ``static``, once)."""

    color: ClassVar[tuple[int, int, int]] = LINE
    static: ClassVar[bool] = False  # lines that never move are read and sent once
    meaning: ClassVar[str] = "relations (springs, magnets)"
    part: ClassVar[str] = "/lines"  # the scene node's name under the component's
    thickness: ClassVar[float] = 1.5  # pixels

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        return [(self.color, self.meaning)]

    def segments(self) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__} must implement segments")

    def read(self) -> Any:
        if self.static and self.handle is not None:
            return None  # nothing to do: no state means no draw
        return self.segments()

    def as_segments(self, state: Any) -> np.ndarray:
        """The (L, 2, 3) segments (m) of a state ``read`` gave (built outside the lock)."""
        return state

    def draw(self, state: Any) -> None:
        seg = np.ascontiguousarray(self.as_segments(state), dtype=np.float32).reshape(-1, 2, 3)
        if len(seg) == 0:
            seg = np.zeros((1, 2, 3), dtype=np.float32)  # viser needs at least one
        if self.handle is None:
            self.handle = self.scene.add_line_segments(
                scene_name(self.component, self.part), seg, self.color,
                thickness=self.thickness, thickness_units="screen", visible=self.visible)
        else:
            self.handle.points = seg


class SpringsRenderer(Lines):
    """A ``SpringGroup``: every spring a line between its two particles."""

    meaning = "springs"

    def segments(self) -> np.ndarray:
        return self.as_segments(self.read())

    def read(self) -> Any:
        # the nodes' positions and the (cached) pairs: the segments are gathered in draw,
        # outside the session lock, and a still net is seen from half the numbers
        group = self.component
        if not isinstance(group.nodes, ParticleGroup) or not len(group):
            return np.zeros((0, 3)), np.zeros((0, 2), dtype=np.int64)
        return group.nodes.positions, group.pairs  # a copy, and a read-only cache

    def as_segments(self, state: Any) -> np.ndarray:
        return segments_between(*state)


class MemberRelationsRenderer(Lines):
    """A group's own single local relations (springs, magnets), as one set of lines."""

    def segments(self) -> np.ndarray:
        parts = [relation_segments(m) for m in self.component.members
                 if isinstance(m, LocalRelation) and len(m)]
        return np.concatenate(parts) if parts else np.zeros((0, 2, 3))


class RigidBodyRenderer(Renderer):
    """A ``Block`` as a box, a ``Plane`` as a thin quad; position and rotation follow."""

    draggable = True

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        return [(SOLID, "rigid body")]

    def read(self) -> Any:
        body = self.component
        return np.asarray(body.position), np.asarray(body.orientation)

    def draw(self, state: Any) -> None:
        pos, q = state
        if self.handle is None:
            body = self.component
            dims = np.asarray(body.size, dtype=float)
            if isinstance(body, Plane):
                dims = np.array([dims[0], dims[1], max(self.size * 0.1, 1e-3)])
            self.handle = self.scene.add_box(
                scene_name(body), dimensions=tuple(dims.tolist()), color=SOLID,
                opacity=0.6 if isinstance(body, Plane) else None, position=pos, wxyz=q,
                visible=self.visible)
        else:
            self.handle.position = pos
            self.handle.wxyz = q

    def pick(self, instance: int | None) -> Component | None:
        return self.component

    def drag_bodies(self, instance: int | None) -> np.ndarray | None:
        return self.component.body_ids()


class MeshRenderer(Renderer):
    """A component's ``mesh_geometry()`` (vertices (V, 3) m, polygons) as a shaded mesh."""

    color: ClassVar[tuple[int, int, int]] = SOLID

    def read(self) -> Any:
        vertices, faces = self.component.mesh_geometry()
        return np.asarray(vertices, dtype=np.float32), triangles(faces)

    def draw(self, state: Any) -> None:
        vertices, tris = state
        if len(tris) == 0:
            return
        if self.handle is None or len(self.handle.faces) != len(tris) or \
                not np.array_equal(self.handle.faces, tris):
            if self.handle is not None:
                self.handle.remove()
            self.handle = self.scene.add_mesh_simple(
                scene_name(self.component, "/mesh"), vertices, tris, color=self.color,
                side="double", flat_shading=True, visible=self.visible)
        else:
            self.handle.vertices = vertices

    def pick(self, instance: int | None) -> Component | None:
        return self.component


def renderer_class(component: Component) -> type[Renderer] | None:
    """The renderer a component's class names with ``renderer = "module:Class"``, if any."""
    for klass in type(component).__mro__:
        spec = vars(klass).get("renderer")
        if isinstance(spec, str):
            module, _, name = spec.partition(":")
            return getattr(importlib.import_module(module), name)
    return None


def default_renderers(component: Component) -> Iterator[type[Renderer]]:
    """The default renderers for one component (not its members)."""
    if isinstance(component, ParticleGroup):
        yield ParticlesRenderer
        return
    if isinstance(component, SpringGroup):
        yield SpringsRenderer
        return
    if isinstance(component, Block | Plane):
        yield RigidBodyRenderer
    if isinstance(component, MeshSource):
        yield MeshRenderer
    if isinstance(component, Group):
        members = component.members
        if any(isinstance(m, Particle) for m in members):
            yield MemberBodiesRenderer
        if any(isinstance(m, LocalRelation) for m in members):
            yield MemberRelationsRenderer


def build(model: Any, scene: Any, size: float) -> list[Renderer]:
    """One renderer per drawn component of ``model``, in tree order."""
    out: list[Renderer] = []

    def visit(node: Component) -> None:
        own = renderer_class(node)
        if own is not None:
            out.append(own(node, scene, size))
            if own.covers:
                return
        else:
            out.extend(cls(node, scene, size) for cls in default_renderers(node))
        if isinstance(node, Group) and not isinstance(node, ParticleGroup):
            for member in node.members:
                visit(member)

    visit(model)
    return out


def mark_size(model: Any) -> float:
    """A size (m) for particle marks: about 1/150 of the model's extent."""
    pos = model.world.bodies.col("pos")
    if len(pos) == 0:
        return 0.05
    extent = float(np.max(np.ptp(pos, axis=0)))
    return max(extent / 150.0, 1e-3) if extent > 0 else 0.05
