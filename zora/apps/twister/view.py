"""How the Twister looks in ``zora view``: columns as cylinders with their bearing circles,
the slab outline, openings and paths. Columns can be picked and dragged across the ground.

Imported only by the GUI (``ColumnSwarm.renderer`` and ``Habitat.renderer`` name these).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from zora.core.component import Component
from zora.view.renderers import BatchedBoxes, Lines, Renderer, scene_name

COLUMN = (70, 95, 140)
TILTED = (210, 70, 50)
CIRCLE = (20, 120, 60)
SEGMENTS = 24


def _cylinder(sides: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A unit cylinder: diameter 1, from z = 0 to z = 1, as triangles."""
    a = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = np.stack([0.5 * np.cos(a), 0.5 * np.sin(a)], axis=1)
    vertices = np.vstack([np.c_[ring, np.zeros(sides)], np.c_[ring, np.ones(sides)],
                          [[0, 0, 0], [0, 0, 1]]]).astype(np.float32)
    faces = []
    for i in range(sides):
        j = (i + 1) % sides
        faces += [(i, j, sides + j), (i, sides + j, sides + i),
                  (2 * sides, j, i), (2 * sides + 1, sides + i, sides + j)]
    return vertices, np.array(faces, dtype=np.uint32)


def _z_to(directions: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) turning +z onto each direction (N, 3)."""
    d = directions / np.maximum(np.linalg.norm(directions, axis=1, keepdims=True), 1e-12)
    w = 1.0 + d[:, 2]
    q = np.stack([w, -d[:, 1], d[:, 0], np.zeros(len(d))], axis=1)
    flip = w < 1e-9
    q[flip] = (0.0, 1.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


class SwarmRenderer(Renderer):
    """Every column a cylinder from foot to top (red when tilted beyond the limit), and its
    bearing circle under the slab."""

    covers = True
    draggable = True
    drag_plane = "horizontal"

    def __init__(self, component: Component, scene: Any, size: float) -> None:
        super().__init__(component, scene, size)
        vertices, faces = _cylinder()
        self._mesh = (vertices, faces)
        self.cylinders = BatchedBoxes(scene, scene_name(component, "/columns"), size)
        self.cylinders.on_create.append(lambda handle: setattr(self, "handle", handle))
        self.circles: Any = None
        self._cols: list[Any] = []

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        return [(COLUMN, "column"), (TILTED, "column tilted beyond the limit"),
                (CIRCLE, "bearing circle under the slab")]

    def read(self) -> Any:
        from zora.apps.twister.metrics import column_table

        swarm = self.component
        cols, _, _ = swarm.column_list()
        return list(cols), column_table(swarm.model), swarm.max_tilt_deg

    def draw(self, state: Any) -> None:
        cols, t, max_tilt = state
        self._cols = cols
        top, foot, d = t["top"], t["foot"], t["diameter"]
        axis = top - foot
        length = np.linalg.norm(axis, axis=1)
        scales = np.stack([d, d, length], axis=1).astype(np.float32)
        colors = np.empty((len(d), 3), dtype=np.uint8)
        colors[:] = COLUMN
        colors[t["tilt_deg"] > max_tilt + 1e-9] = TILTED
        self.cylinders.draw(foot, colors, scales=scales, wxyzs=_z_to(axis).astype(np.float32),
                            vertices=self._mesh[0], faces=self._mesh[1], visible=self.visible)
        a = np.linspace(0, 2 * np.pi, SEGMENTS + 1)
        ring = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
        pts = top[:, None, :] + t["bearing_radius"][:, None, None] * ring[None]
        seg = np.stack([pts[:, :-1], pts[:, 1:]], axis=2).reshape(-1, 2, 3).astype(np.float32)
        if len(seg) == 0:
            seg = np.zeros((1, 2, 3), dtype=np.float32)
        if self.circles is None:
            self.circles = self.scene.add_line_segments(
                scene_name(self.component, "/bearing"), seg, CIRCLE, thickness=1.0,
                thickness_units="screen", visible=self.visible)
        else:
            self.circles.points = seg

    def nodes(self) -> list[Any]:
        return [n for n in (self.handle, self.circles) if n is not None]

    def pick(self, instance: int | None) -> Component | None:
        if instance is None or not 0 <= instance < len(self._cols):
            return None
        return self._cols[instance]

    def drag_bodies(self, instance: int | None) -> np.ndarray | None:
        column = self.pick(instance)
        if column is None or column.removed:
            return None
        return np.array([column.foot.id, column.top.id], dtype=np.int64)


class HabitatRenderer(Lines):
    """The slab outline and openings at slab height, joints, and each path on the ground as
    the outline of its width."""

    color = (90, 90, 110)
    static = True
    meaning = "slab edge and openings, joints, paths (on the ground, at their width)"

    def segments(self) -> np.ndarray:
        plan = self.component.plan()
        bands = [ring for p in plan.paths for ring in p.outlines()]
        parts = []
        for ring, z, closed in ([(plan.outline, plan.height, True)]
                                + [(o, plan.height, True) for o in plan.openings]
                                + [(j, plan.height, False) for j in plan.joints]
                                + [(b, 0.0, True) for b in bands]):
            pts = np.c_[ring, np.full(len(ring), z)]
            if closed:
                pts = np.vstack([pts, pts[:1]])
            parts.append(np.stack([pts[:-1], pts[1:]], axis=1))
        return np.concatenate(parts) if parts else np.zeros((0, 2, 3))
