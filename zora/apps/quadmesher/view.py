"""How the QuadMesher looks in ``zora view``: the quads shaded by how far their corners are
from right angles, the nodes (which can be picked and dragged) and the edges.

Imported only by the GUI (``QuadMesher.renderer`` and ``Scene.renderer`` name these).
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.view.renderers import Lines, ParticlesRenderer, Renderer, SpringsRenderer, scene_name

#: seconds between re-sorting the quads into colour bands while the mesh keeps its quads
#: (re-sending a 5,000-quad mesh's bands every frame cost half the frame)
RECOLOUR_EVERY = 1.0

# corner-angle deviation bands (degrees) and their colours: good to poor
BANDS = ((0.0, 5.0, (120, 190, 120)), (5.0, 10.0, (200, 200, 110)),
         (10.0, 20.0, (230, 150, 80)), (20.0, 180.0, (220, 70, 60)))


def angle_deviation(p: np.ndarray) -> np.ndarray:
    """Per quad (F, 4, 3): the largest deviation of its corner angles from 90 degrees."""
    from zora.apps.quadmesher.metrics import corner_deviation

    return corner_deviation(p).max(axis=1)


class MeshQualityRenderer(Renderer):
    """The quad mesh in four colour bands of corner-angle deviation, with its nodes and
    edges drawn by the default renderers (so nodes can be dragged)."""

    covers = True
    draggable = True

    def __init__(self, component: Component, scene: Any, size: float) -> None:
        super().__init__(component, scene, size)
        self.bands: dict[int, Any] = {}
        self._quads: np.ndarray | None = None  # the quads the bands were sorted for
        self._banded = 0.0  # when (time.monotonic(), s)
        self.nodes_renderer = ParticlesRenderer(component.nodes, scene, size)
        self.edges_renderer = SpringsRenderer(component.find("edges"), scene, size)
        self.label = f"{component.name} (quad mesh)"

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        bands = [(color, f"quad corners off 90 deg by {lo:g}-{hi:g} deg" if hi < 180 else
                  f"quad corners off 90 deg by {lo:g} deg or more")
                 for lo, hi, color in BANDS]
        return [*bands, *self.nodes_renderer.legend(), *self.edges_renderer.legend()]

    def read(self) -> Any:
        pos, quads = self.component.mesh_geometry()
        return (np.asarray(pos, dtype=np.float32), np.asarray(quads),
                self.nodes_renderer.read(), self.edges_renderer.read())

    def draw(self, state: Any) -> None:
        pos, quads, nodes, edges = state
        self.nodes_renderer.visible = self.edges_renderer.visible = self.visible
        self.nodes_renderer.draw(nodes)
        self.edges_renderer.draw(edges)
        self.handle = self.nodes_renderer.handle  # picking and dragging act on the nodes
        now = time.monotonic()
        same = self._quads is not None and np.array_equal(self._quads, quads)
        if same and self.bands and now - self._banded < RECOLOUR_EVERY:
            # the same quads: move the band meshes' vertices, keep their colours a while
            for band in self.bands.values():
                band.vertices = pos
                band.visible = self.visible and band.visible
            return
        self._quads, self._banded = quads, now
        dev = angle_deviation(pos[quads]) if len(quads) else np.zeros(0)
        for k, (lo, hi, color) in enumerate(BANDS):
            mine = quads[(dev >= lo) & (dev < hi)]
            tris = np.concatenate([mine[:, [0, 1, 2]], mine[:, [0, 2, 3]]]).astype(np.uint32)
            old = self.bands.get(k)
            if len(tris) == 0:
                if old is not None:
                    old.visible = False
                continue
            if old is not None and old.faces.shape == tris.shape and \
                    np.array_equal(old.faces, tris):
                old.vertices = pos
                old.visible = self.visible
                continue
            if old is not None:
                old.remove()
            self.bands[k] = self.scene.add_mesh_simple(
                scene_name(self.component, f"/quads{k}"), pos, tris, color=color,
                side="double", flat_shading=True, visible=self.visible)

    def nodes(self) -> list[Any]:
        return [*self.bands.values(), *self.nodes_renderer.nodes(),
                *self.edges_renderer.nodes()]

    def pick(self, instance: int | None) -> Component | None:
        return self.nodes_renderer.pick(instance)

    def drag_bodies(self, instance: int | None) -> np.ndarray | None:
        return self.nodes_renderer.drag_bodies(instance)

    def drawn_positions_of(self, body_ids: np.ndarray) -> np.ndarray:
        return self.nodes_renderer.drawn_positions_of(body_ids)


class SceneRenderer(Lines):
    """The lines the mesh aligns with: the floor circle and every opening's sides, drawn
    on the sphere (they do not move, so they are sent once); and the gaps between them
    that no whole number of quads fits (``GapsRenderer``)."""

    color = (30, 90, 200)
    static = True
    meaning = "the floor and openings the mesh follows"

    def __init__(self, component: Component, scene: Any, size: float) -> None:
        super().__init__(component, scene, size)
        self.gaps = GapsRenderer(component, scene, size)

    def legend(self) -> list[tuple[tuple[int, int, int], str]]:
        return [*super().legend(), *self.gaps.legend()]

    def read(self) -> Any:
        lines, gaps = super().read(), self.gaps.read()
        return None if lines is None and gaps is None else (lines, gaps)  # None: as drawn

    def draw(self, state: Any) -> None:
        lines, gaps = state
        if lines is not None:
            super().draw(lines)
        if gaps is not None:
            self.gaps.visible = self.visible
            self.gaps.draw(gaps)

    def nodes(self) -> list[Any]:
        return [*super().nodes(), *self.gaps.nodes()]

    def segments(self) -> np.ndarray:
        from zora.apps.quadmesher.metrics import plane_curve
        from zora.apps.quadmesher.scene import from_dict

        scene = from_dict(json.loads(self.component.spec))
        parts = []
        for _, point, normal, arc in scene.planes():
            pts = plane_curve(scene, point, normal, arc, count=48 if arc is None else 12)
            if arc is None:
                pts = np.vstack([pts, pts[:1]])
            parts.append(np.stack([pts[:-1], pts[1:]], axis=1))
        return np.concatenate(parts)


class GapsRenderer(Lines):
    """The scene's gaps that no whole number of quads fits at the mesher's edge length
    (``Scene.misfits``): each an arc along the sphere between its two ends, drawn a
    hundredth of the radius outside it so the mesh does not hide it. Read again when
    the scene or the edge length changes."""

    color = (235, 120, 20)
    meaning = "gaps that no whole number of quads fits (quads across 20 % or more off)"
    part = "/gaps"
    thickness = 5.0

    def __init__(self, component: Component, scene: Any, size: float) -> None:
        super().__init__(component, scene, size)
        self._for: tuple[str, float | None] | None = None
        self._segments = np.zeros((0, 2, 3))
        self._drawn: np.ndarray | None = None  # the segments sent last

    def read(self) -> Any:
        segments = self.segments()
        return None if segments is self._drawn else segments  # None: nothing new to send

    def draw(self, state: Any) -> None:
        super().draw(state)
        self._drawn = state

    def segments(self) -> np.ndarray:
        from zora.apps.quadmesher.scene import from_dict

        model = self.component.model
        mesher = model.find("mesher") if model is not None else None
        spec = self.component.spec
        h = mesher.edge_length if mesher is not None else None
        if self._for != (spec, h):  # the scene read only when it or the edge changed
            self._for = (spec, h)
            scene = from_dict(json.loads(spec))
            t = np.linspace(0.0, 1.0, 12)[:, None]
            parts = []
            for gap in scene.misfits(h):
                a, b = gap.ends - scene.centre
                # along the great circle through both ends (a straight chord cuts inside)
                arc = (1.0 - t) * a + t * b
                arc *= 1.01 * scene.radius / np.linalg.norm(arc, axis=1)[:, None]
                arc += scene.centre
                parts.append(np.stack([arc[:-1], arc[1:]], axis=1))
            self._segments = np.concatenate(parts) if parts else np.zeros((0, 2, 3))
        return self._segments
