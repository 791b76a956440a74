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
from zora.view import camera
from zora.view import renderers as rnd
from zora.view.names import tree_name
from zora.view.panels import (
    FilePanel,
    PlotPanel,
    PropertyPanel,
    RunPanel,
    VariantsPanel,
    ViewPanel,
    page_title,
)
from zora.view.session import Session
from zora.view.stillness import looks_the_same
from zora.view.tree import TreePanel

LIGHTING = ("studio", "plain")
#: seconds after the viewer moved a camera in which the camera the browser reports back is
#: taken as the viewer's own move, not the user's
CAMERA_GRACE = 1.5
#: a body that moved less than this share of a mark's size since it was last sent is not
#: sent again (drift adds up until it is)
STILL = 0.01
#: seconds between two frames while nothing visible changes
STILL_PERIOD = 0.1
#: seconds ``close`` waits for a frame or an event being drawn before the server stops
#: (a batch of a big model on a busy machine holds the session's lock a few seconds)
CLOSE_WAIT = 120.0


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
        title = f"ZORA · {session.model.name or 'model'}"
        self.server.gui.set_panel_label(title)
        self.server.gui.add_html(page_title(title))  # the browser tab names the model too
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
        self._last_drawn: dict[rnd.Renderer, tuple[bool, Any]] = {}  # visible, state
        self._drags: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, float]] = {}
        self._highlight: Any = None
        self._held_marks: Any = None
        self._grid: Any = None
        self._grid_label: Any = None
        self._grid_laid: tuple = ()  # cell, width, x, y, z (m) of the grid sent
        # the camera: framed on load, on reset and as the model grows, until a user moves it
        self.view = "perspective"
        self.direction: np.ndarray | None = None  # a fit's own direction, else the view's
        self.follow = True
        self.framed: camera.Framing | None = None
        # client id -> when the viewer last moved its camera, and to where
        self._moved_camera: dict[int, tuple[float, camera.Framing | None]] = {}
        self._last_fit_check = 0.0
        self.frames = 0
        self.frames_changed = 0  # frames that sent a visible change
        self.frame_seconds = 0.0
        gui = self.server.gui
        self.run_panel = RunPanel(gui, session)
        self.view_panel = ViewPanel(gui, self.look, self._set_follow)
        self.properties = PropertyPanel(gui, session)
        self.tree = TreePanel(gui, session, lambda c: self.select(c, reveal=False))
        self.plots = PlotPanel(gui, session)
        self.files = FilePanel(gui, session, self.notify)
        self.variants = VariantsPanel(gui, session, self.notify)
        self.layers = gui.add_folder("Layers", expand_by_default=False)
        self._layer_boxes: list[Any] = []
        self._stop = threading.Event()
        # the session events being handled, counted (no lock is held while one is:
        # the session emits "error" under its own lock, which a rebuild takes too)
        self._handling = threading.Condition()
        self._events_in_hand = 0
        session.listen(self._session_event)
        self.server.on_client_connect(self._connected)
        self._build_scene()
        self.tree.refresh(force=True)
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
        """Stop sending frames and shut the server down (the session keeps running).
        The frame thread finishes its frame, and a session event being handled (a
        Reset clicked: the tree rebuilt) its rebuild, for up to ``CLOSE_WAIT`` seconds
        each, however long the session's lock keeps them: what is sent after the
        server stopped is never delivered, and viser warns of it."""
        self._stop.set()
        self.session.unlisten(self._session_event)
        # generous limits, so a stuck model never keeps the server from stopping
        with self._handling:  # a reset a button started rebuilds the page to its end
            self._handling.wait_for(lambda: self._events_in_hand == 0, timeout=CLOSE_WAIT)
        self._thread.join(timeout=CLOSE_WAIT)
        self.server.stop()

    # -- scene --------------------------------------------------------------------------------

    def _build_scene(self, frame: bool = True) -> None:
        with self._scene_lock:
            self._rebuild(frame)

    def _rebuild(self, frame: bool = True) -> None:
        for r in self.renderers:
            r.remove()
        for box in self._layer_boxes:
            box.remove()
        self._layer_boxes = []
        self._wired.clear()
        self._last_drawn.clear()
        model = self.session.model
        with self.session.lock:
            size = rnd.mark_size(model)
            self.renderers = rnd.build(model, self.server.scene, size)
            bounds = self._bounds()
        with self.layers:
            for r in self.renderers:
                box = self.server.gui.add_checkbox(r.label, r.visible)
                box.on_update(lambda _, r=r, b=box: r.set_visible(b.value))
                self._layer_boxes.append(box)
        self.view_panel.legend(self.renderers)
        self.size = size
        if frame:  # a new model (not an undo): the camera frames it and follows again
            self._set_follow(True)
            if bounds is not None:
                self._fit(*bounds)
        self.frame()

    # -- camera and ground --------------------------------------------------------------------

    def _bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The box (m) around every body (under the session lock)."""
        return camera.bounds(self.session.model.world.bodies.col("pos"))

    def look(self, view: str, client: Any = None) -> None:
        """Frame the whole model from ``view`` in one client's browser, or in all of them
        ("fit": from where that client looks now); the camera follows the model again."""
        if view == "fit":
            cam = None if client is None else reported_camera(client)
            if cam is not None:
                self.direction = np.asarray(cam.position) - np.asarray(cam.look_at)
        else:
            self.view, self.direction = view, None
        self._set_follow(True)
        with self.session.lock:
            bounds = self._bounds()
        if bounds is not None:
            self._fit(*bounds, clients=None if client is None else [client])

    def _set_follow(self, follow: bool) -> None:
        self.follow = follow
        if self.view_panel.follow.value != follow:
            self.view_panel.follow.value = follow

    def _fit(self, lo: np.ndarray, hi: np.ndarray, clients: list[Any] | None = None) -> None:
        """Point the cameras at the box ``lo``..``hi`` (m), from the named view or from the
        direction of the last fit, and lay the ground grid under it."""
        initial = self.server.initial_camera
        direction = self.direction
        pose = camera.framing(lo, hi, self.view, fov=initial.fov, direction=direction)
        self.framed = pose
        initial.up_direction = tuple(pose.up.tolist())
        initial.position = tuple(pose.position.tolist())
        initial.look_at = tuple(pose.look_at.tolist())
        targets = self.server.get_clients().values() if clients is None else clients
        for client in targets:
            cam = reported_camera(client)
            if cam is None:  # the page opens at the initial camera
                continue
            aspect = cam.image_width / max(cam.image_height, 1)
            self._place(client, camera.framing(lo, hi, self.view, fov=cam.fov or initial.fov,
                                               aspect=aspect or 1.6, direction=direction))
        self._lay_grid(lo, hi)

    def _place(self, client: Any, pose: camera.Framing) -> None:
        self._moved_camera[client.client_id] = (time.monotonic(), pose)
        with client.atomic():
            client.camera.up_direction = tuple(pose.up.tolist())
            client.camera.position = tuple(pose.position.tolist())
            client.camera.look_at = tuple(pose.look_at.tolist())

    def _connected(self, client: Any) -> None:
        # a new page starts at the initial camera, which frames the model
        self._moved_camera[client.client_id] = (time.monotonic(), self.framed)
        client.camera.on_update(self._camera_moved)

    def _camera_moved(self, cam: Any) -> None:
        """A browser reported its camera: a move the viewer did not make is the user's, and
        the camera stops following the model."""
        if not self.follow or self.framed is None:
            return
        when, pose = self._moved_camera.get(cam.client.client_id, (0.0, None))
        if pose is None or time.monotonic() - when < CAMERA_GRACE:
            return
        off = max(np.linalg.norm(np.asarray(cam.position) - pose.position),
                  np.linalg.norm(np.asarray(cam.look_at) - pose.look_at))
        if off > 0.02 * pose.radius:
            self._set_follow(False)

    def _follow(self) -> None:
        """Frame the model again if it grew out of the view (or shrank well inside it),
        but never while the user drags something: the pointer works in the view it sees."""
        now = time.monotonic()
        if not self.follow or self._drags or now - self._last_fit_check < 0.5:
            return
        self._last_fit_check = now
        with self.session.lock:
            box = self._bounds()
        if box is not None and (self.framed is None or camera.outgrown(self.framed, *box)):
            self._fit(*box)

    def _lay_grid(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """A ground grid at z = 0 (or under the model if it reaches lower), cells of a round
        size, with the cell size written at its corner and in the View panel."""
        extent = float(max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-3))
        cell = camera.grid_scale(extent)
        cells = int(np.ceil(extent * 1.6 / cell / 2)) * 2 + 2
        width = cells * cell
        centre = (lo + hi) / 2
        z = min(0.0, float(lo[2]))
        x0 = float(np.round(centre[0] / cell) * cell)
        y0 = float(np.round(centre[1] / cell) * cell)
        laid = (cell, width, x0, y0, z)
        if laid == self._grid_laid:
            return  # the same grid: the model grew within it
        self._grid_laid = laid
        if self._grid is not None:
            self._grid.remove()
            self._grid_label.remove()
        self._grid = self.server.scene.add_grid(
            "/zora-ground", width=width, height=width, plane="xy", cell_size=cell,
            section_size=cell * 5, cell_color=(215, 215, 215), section_color=(160, 160, 160),
            position=(x0, y0, z), shadow_opacity=0.0)
        text = camera.length_text(cell)
        self._grid_label = self.server.scene.add_label(
            "/zora-ground-scale", f"grid: {text} cells",
            position=(x0 - width / 2, y0 - width / 2, z), anchor="bottom-left")
        self.view_panel.scale(cell)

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
            held = self._held_positions()
        with self.server.atomic():
            changed = False
            for r, state in zip(self.renderers, states, strict=True):
                if state is not None and not self._still(r, state):
                    r.draw(state)
                    changed = True
                    if r.handle is not None and self._wired.get(id(r)) is not r.handle:
                        self._wire(r)
            self._draw_highlight(selected)
            self._draw_held(held)
        self.frames += 1
        self.frames_changed += changed
        self.frame_seconds += time.perf_counter() - start

    def _still(self, r: rnd.Renderer, state: Any) -> bool:
        """Whether ``r`` last drew a picture that ``state`` would not visibly change (a
        hundredth of a mark, in metres); if not, ``state`` is taken as drawn."""
        last = self._last_drawn.get(r)
        if last is not None and last[0] == r.visible and \
                looks_the_same(last[1], state, self.size * STILL):
            return True
        self._last_drawn[r] = (r.visible, state)
        return False

    def _frames(self) -> None:
        period = 1.0 / self.fps
        changed = -1
        while not self._stop.is_set():
            start = time.perf_counter()
            try:
                self.frame()
                self._follow()
                self.run_panel.refresh()
                self.properties.refresh()
                self.tree.refresh()
                self.plots.refresh()
            except Exception as exc:  # keep serving; show what went wrong
                self.session.error = f"view: {type(exc).__name__}: {exc}"
            # the frame's wall time: reading under the session's lock, drawing and sending
            # all keep the simulation from its cores or its lock
            took = time.perf_counter() - start
            # a frame that found nothing moved is followed by a longer look away: a still
            # model is read a few times a second, not thirty
            wait = max(period - took, took * (1.0 / self.frame_share - 1.0))
            if self.frames_changed == changed:
                wait = max(wait, STILL_PERIOD - took)
            changed = self.frames_changed
            self._stop.wait(wait)

    def _session_event(self, event: str) -> None:
        with self._handling:
            if self._stop.is_set():  # closing: nothing more is sent
                return
            self._events_in_hand += 1
        try:
            self._handle_event(event)
        finally:
            with self._handling:  # close waits for the count to reach nothing
                self._events_in_hand -= 1
                self._handling.notify_all()

    def _handle_event(self, event: str) -> None:
        if event in ("reset", "replaced"):  # a new model; an undo or a variant is seen
            self.selected = None             # from where the user looks now
            self.properties.show(None)
            self.tree.reveal(None)
            self._build_scene(frame=event == "reset")
            self.tree.refresh(force=True)
        elif event == "error" and self.session.error:
            self.notify(self.session.error)

    # -- selection ----------------------------------------------------------------------------

    def select(self, component: Component | None, reveal: bool = True) -> None:
        """Show ``component``'s properties, mark it in the 3D view and (``reveal``, for a
        pick in the 3D view) show it in the tree."""
        self.selected = component
        self.properties.show(component)
        if reveal:
            self.tree.reveal(component)

    def _selected_position(self) -> np.ndarray | None:
        node = self.selected
        if node is None or node.removed or not hasattr(node, "position"):
            return None
        try:
            return np.asarray(node.position, dtype=np.float64)
        except Exception:
            return None

    def _held_positions(self) -> np.ndarray:
        ids = np.array(self.session.held, dtype=np.int64)
        if len(ids) == 0:
            return np.zeros((0, 3))
        bodies = self.session.model.world.bodies
        ids = ids[bodies.alive(ids)]
        return bodies.col("pos")[bodies.rows(ids)].copy()

    def _draw_held(self, positions: np.ndarray) -> None:
        """Mark what is being dragged: a ring of points at every held body."""
        if len(positions) == 0:
            if self._held_marks is not None:
                self._held_marks.visible = False
            return
        pts = positions.astype(np.float32)
        colors = np.tile(np.array(rnd.HELD_COLOR, dtype=np.uint8), (len(pts), 1))
        if self._held_marks is None or len(self._held_marks.points) != len(pts):
            if self._held_marks is not None:
                self._held_marks.remove()
            self._held_marks = self.server.scene.add_point_cloud(
                "/zora-held", pts, colors, point_size=self.size * 5, point_shape="circle")
        else:
            self._held_marks.points = pts
            self._held_marks.visible = True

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

        for modifier, pin in ((None, False), ("shift", True)):  # shift-drag pins
            @handle.on_drag(modifier=modifier)
            async def dragged(event: Any, r: rnd.Renderer = r, pin: bool = pin) -> None:
                self.drag(r, event.phase, event.instance_index, event.start_position,
                          event.end_position, event.client.camera.position,
                          event.client_id, pin=pin)

    def drag(self, r: rnd.Renderer, phase: str, instance: int | None, grab: Any,
             pointer: Any, camera: Any, client: int = 0, pin: bool = False) -> None:
        """One drag event: hold the picked bodies at the pointer; at the end release them,
        or with ``pin`` (shift held) fix them where they were dropped. The model as it was
        before the drag is kept for one undo."""
        key = (client, id(r))
        if phase == "start":
            with self.session.lock:
                ids = r.drag_bodies(instance)
                if ids is None or len(ids) == 0:
                    return
                # from where the bodies were drawn (what the user grabbed), not where a
                # fast run has taken them since
                offsets = r.drawn_positions_of(ids) - np.asarray(grab, dtype=np.float64)
                picked = r.pick(instance)
                name = tree_name(picked) if picked is not None else "bodies"
                self.session.checkpoint(f"{'pin' if pin else 'drag'} {name}")
            self._drags[key] = (ids, offsets, float(grab[2]))
            if picked is not None:
                self.select(picked)
        drag = self._drags.get(key)
        if drag is None:
            return
        ids, offsets, z0 = drag
        if phase == "end":
            if pin:
                self.session.pin(ids)
            self.session.release(ids)
            del self._drags[key]
            return
        target = np.asarray(pointer, dtype=np.float64)
        if r.drag_plane == "horizontal":
            target = _on_level(np.asarray(camera, dtype=np.float64), target, z0)
        self.session.hold(ids, target + offsets)


def reported_camera(client: Any) -> Any | None:
    """The client's camera once its page has reported one (viser's camera handle asserts
    until then), else None."""
    cam = client.camera
    try:
        cam.position  # noqa: B018 (asserts until the page reported its camera)
    except AssertionError:
        return None
    return cam


def _on_level(camera: np.ndarray, through: np.ndarray, z: float) -> np.ndarray:
    """Where the ray from ``camera`` through ``through`` meets the level ``z`` (m)."""
    d = through - camera
    if abs(d[2]) < 1e-9:
        return through
    t = (z - camera[2]) / d[2]
    if t <= 0:
        return through
    return camera + t * d
