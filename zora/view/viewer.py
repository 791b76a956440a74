"""The browser GUI: a viser server showing a running model, with picking and dragging.

``Viewer(session)`` serves the panels and the 3D view; a frame thread copies the model's
state under the session lock about ``fps`` times a second and sends it to the browsers.
Clicking a drawn body selects it; dragging holds it at the pointer (in the plane facing
the camera, or on the ground for renderers that say so) and releases it on mouse-up.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.view import renderers as rnd
from zora.view.panels import FilePanel, PlotPanel, PropertyPanel, RunPanel, TreePanel
from zora.view.session import Session

LIGHTING = ("studio", "plain")


class Viewer:
    """Serve ``session``'s model at http://host:port.

    Args:
        session: the running model.
        host: address to bind (127.0.0.1: this machine only).
        port: TCP port (0: any free port).
        fps: frames per second sent to the browsers, at most.
        frame_share: the largest share of the time the frames may take: a frame that took
            t seconds is followed by a wait of at least t (1 / share - 1), so a big model
            gets fewer frames instead of a slower run.
        lighting: ``"studio"`` (an environment map and shadows: for a graphics card) or
            ``"plain"`` (directional lights only: fast where the browser renders in
            software, as on a machine without a GPU).
    """

    def __init__(self, session: Session, *, host: str = "127.0.0.1", port: int = 8080,
                 fps: float = 30.0, frame_share: float = 0.25,
                 lighting: str = "studio") -> None:
        import viser

        if lighting not in LIGHTING:
            raise ValueError(f"lighting {lighting!r}: choose one of {', '.join(LIGHTING)}")

        self.session = session
        if not 0.0 < frame_share <= 1.0:
            raise ValueError(f"frame_share {frame_share!r}: expected a share in (0, 1]")
        self.fps = fps
        self.frame_share = frame_share
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.server.gui.configure_theme(control_width="large", dark_mode=False,
                                        show_logo=False)
        self.server.scene.set_up_direction("+z")
        # viser serves a fixed page title; the panel's label names the model
        self.server.gui.set_panel_label(f"ZORA · {session.model.name or 'model'}")
        if lighting == "plain":
            # image-based lighting costs a software renderer most of each frame
            self.server.scene.configure_environment_map(hdri=None)
            self.server.scene.configure_default_lights(True, cast_shadow=False)
            # the environment's fill light, from the sky and (dimmer) the ground
            self.server.scene.add_light_hemisphere("/zora-fill", sky_color=(255, 255, 255),
                                                   ground_color=(150, 150, 150),
                                                   intensity=1.5)
        self.selected: Component | None = None
        self.renderers: list[rnd.Renderer] = []
        self._scene_lock = threading.RLock()  # a frame never draws a scene being rebuilt
        self._wired: dict[int, Any] = {}
        self._drags: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, float]] = {}
        self._highlight: Any = None
        self.frames = 0
        self.frame_seconds = 0.0
        gui = self.server.gui
        self.run_panel = RunPanel(gui, session)
        self.properties = PropertyPanel(gui, session)
        self.tree = TreePanel(gui, session, self.select)
        self.plots = PlotPanel(gui, session)
        self.files = FilePanel(gui, session, self.notify)
        self.layers = gui.add_folder("Layers", expand_by_default=False)
        self._layer_boxes: list[Any] = []
        session.listen(self._session_event)
        self._build_scene()
        self.tree.refresh(force=True)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._frames, name="zora-view", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:" \
               f"{self.server.get_port()}"

    def notify(self, message: str) -> None:
        """Show ``message`` in every connected browser for a few seconds."""
        for client in self.server.get_clients().values():
            client.add_notification("zora", message, auto_close_seconds=4.0)

    def close(self) -> None:
        """Stop sending frames and shut the server down (the session keeps running)."""
        self._stop.set()
        self._thread.join(timeout=5)
        self.server.stop()

    # -- scene --------------------------------------------------------------------------------

    def _build_scene(self) -> None:
        with self._scene_lock:
            self._rebuild()

    def _rebuild(self) -> None:
        for r in self.renderers:
            r.remove()
        for box in self._layer_boxes:
            box.remove()
        self._layer_boxes = []
        self._wired.clear()
        model = self.session.model
        with self.session.lock:
            size = rnd.mark_size(model)
            self.renderers = rnd.build(model, self.server.scene, size)
            self._frame_camera(model)
        with self.layers:
            for r in self.renderers:
                box = self.server.gui.add_checkbox(r.label, r.visible)
                box.on_update(lambda _, r=r, b=box: r.set_visible(b.value))
                self._layer_boxes.append(box)
        self.size = size
        self.frame()

    def _frame_camera(self, model: Any) -> None:
        pos = model.world.bodies.col("pos")
        if len(pos) == 0:
            return
        lo, hi = pos.min(axis=0), pos.max(axis=0)
        centre = (lo + hi) / 2
        extent = float(max(np.max(hi - lo), 1.0))
        cam = self.server.initial_camera
        cam.look_at = tuple(centre.tolist())
        cam.position = tuple((centre + np.array([-0.45, -0.6, 0.45]) * extent).tolist())

    def frame(self) -> None:
        """Copy the model's state and send one frame (drops nothing in the simulation)."""
        with self._scene_lock:
            self._frame()

    def _frame(self) -> None:
        start = time.perf_counter()
        with self.session.lock:
            states = []
            for r in self.renderers:
                try:
                    states.append(r.read())
                except Exception:  # a component removed by an agent since the last frame
                    states.append(None)
            selected = self._selected_position()
        with self.server.atomic():
            for r, state in zip(self.renderers, states, strict=True):
                if state is not None:
                    r.draw(state)
                    if r.handle is not None and self._wired.get(id(r)) is not r.handle:
                        self._wire(r)
            self._draw_highlight(selected)
        self.frames += 1
        self.frame_seconds += time.perf_counter() - start

    def _frames(self) -> None:
        period = 1.0 / self.fps
        while not self._stop.is_set():
            start = time.perf_counter()
            try:
                self.frame()
                self.run_panel.refresh()
                self.properties.refresh()
                self.tree.refresh()
                self.plots.refresh()
            except Exception as exc:  # keep serving; show what went wrong
                self.session.error = f"view: {type(exc).__name__}: {exc}"
            # the frame's wall time: reading under the session's lock, drawing and sending
            # all keep the simulation from its cores or its lock
            took = time.perf_counter() - start
            self._stop.wait(max(period - took, took * (1.0 / self.frame_share - 1.0)))

    def _session_event(self, event: str) -> None:
        if event == "reset":
            self.selected = None
            self.properties.show(None)
            self._build_scene()
            self.tree.refresh(force=True)
        elif event == "error" and self.session.error:
            self.notify(self.session.error)

    # -- selection ----------------------------------------------------------------------------

    def select(self, component: Component | None) -> None:
        """Show ``component``'s properties and mark it in the 3D view."""
        self.selected = component
        self.properties.show(component)

    def _selected_position(self) -> np.ndarray | None:
        node = self.selected
        if node is None or node.removed or not hasattr(node, "position"):
            return None
        try:
            return np.asarray(node.position, dtype=np.float64)
        except Exception:
            return None

    def _draw_highlight(self, position: np.ndarray | None) -> None:
        if position is None:
            if self._highlight is not None:
                self._highlight.visible = False
            return
        if self._highlight is None:
            self._highlight = self.server.scene.add_icosphere(
                "/zora-selection", radius=self.size * 1.6, color=(250, 200, 0),
                opacity=0.6, position=tuple(position.tolist()))
        self._highlight.visible = True
        self._highlight.position = tuple(position.tolist())

    # -- picking and dragging -----------------------------------------------------------------

    def _wire(self, r: rnd.Renderer) -> None:
        handle = r.handle
        self._wired[id(r)] = handle
        if not callable(getattr(type(handle), "on_click", None)):
            return  # lines are drawn, not picked

        @handle.on_click
        async def clicked(event: Any, r: rnd.Renderer = r) -> None:
            with self.session.lock:
                picked = r.pick(event.instance_index)
            if picked is not None:
                self.select(picked)

        if not r.draggable:
            return

        @handle.on_drag
        async def dragged(event: Any, r: rnd.Renderer = r) -> None:
            self.drag(r, event.phase, event.instance_index, event.start_position,
                      event.end_position, event.client.camera.position, event.client_id)

    def drag(self, r: rnd.Renderer, phase: str, instance: int | None, grab: Any,
             pointer: Any, camera: Any, client: int = 0) -> None:
        """One drag event: hold the picked bodies at the pointer; release them at the end."""
        key = (client, id(r))
        if phase == "start":
            with self.session.lock:
                ids = r.drag_bodies(instance)
                if ids is None or len(ids) == 0:
                    return
                offsets = r.positions_of(ids) - np.asarray(grab, dtype=np.float64)
                picked = r.pick(instance)
            self._drags[key] = (ids, offsets, float(grab[2]))
            if picked is not None:
                self.select(picked)
        drag = self._drags.get(key)
        if drag is None:
            return
        ids, offsets, z0 = drag
        if phase == "end":
            self.session.release(ids)
            del self._drags[key]
            return
        target = np.asarray(pointer, dtype=np.float64)
        if r.drag_plane == "horizontal":
            target = _on_level(np.asarray(camera, dtype=np.float64), target, z0)
        self.session.hold(ids, target + offsets)


def _on_level(camera: np.ndarray, through: np.ndarray, z: float) -> np.ndarray:
    """Where the ray from ``camera`` through ``through`` meets the level ``z`` (m)."""
    d = through - camera
    if abs(d[2]) < 1e-9:
        return through
    t = (z - camera[2]) / d[2]
    if t <= 0:
        return through
    return camera + t * d
