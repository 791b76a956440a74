"""A model being viewed: it runs in a thread of its own, and every edit lands between steps.

The session owns the model and one lock. The simulation thread takes the lock for a batch
of ``steps_per_frame`` steps at a time; the GUI takes it to read a frame, apply a property
edit or hold a dragged body. So what the simulation computes never depends on when frames
are drawn: the view drops frames, never steps. Nothing here imports the GUI library.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from zora.core.errors import ModelDegenerate, SimulationDiverged, UnstableStep
from zora.core.hooks import Bulk
from zora.io import loads, to_bytes
from zora.model import Model

Listener = Callable[[str], None]


class History:
    """The model's numeric metrics over time, as columns (a bounded window)."""

    def __init__(self, length: int = 600) -> None:
        self.length = length
        self.columns: dict[str, deque[float]] = {}

    def record(self, values: dict[str, Any]) -> None:
        numeric = {k: float(v) for k, v in values.items()
                   if isinstance(v, int | float | np.integer | np.floating)
                   and not isinstance(v, bool | np.bool_) and math.isfinite(float(v))}
        if "time_s" not in numeric:
            return
        for key in numeric.keys() - self.columns.keys():
            self.columns[key] = deque([math.nan] * len(self), maxlen=self.length)
        for key, column in self.columns.items():
            column.append(numeric.get(key, math.nan))

    def __len__(self) -> int:
        return len(self.columns.get("time_s", ()))

    def series(self, key: str) -> np.ndarray:
        return np.array(self.columns.get(key, ()), dtype=np.float64)

    def clear(self) -> None:
        self.columns.clear()


@dataclass(frozen=True)
class Snapshot:
    """A kept state: the model's file (bytes), its metrics then and the parameter edits
    that made it (so a restart after restoring it regrows this variant)."""

    name: str
    data: bytes
    metrics: dict[str, Any]
    edits: dict[tuple[int, str], tuple[str, Any]]


class Session:
    """Runs ``model`` in a background thread and serialises every access to it.

    Args:
        model: the model to run.
        paused: start paused (``play()`` starts it).
        steps_per_frame: steps taken per batch, between two chances for the GUI to act.
        metrics_every: seconds (wall clock) between two records of the model's metrics.
    """

    def __init__(self, model: Model, *, paused: bool = False, steps_per_frame: int = 1,
                 metrics_every: float = 0.25) -> None:
        self.lock = threading.RLock()
        self.model = model
        self.initial = to_bytes(model)
        # (uid, property) -> (path, value), in order; uids are saved, so they name the same
        # component after a restart even where names repeat (163 columns called "column")
        self.edits: dict[tuple[int, str], tuple[str, Any]] = {}
        self.steps_per_frame = max(1, int(steps_per_frame))
        self.metrics_every = metrics_every
        self.history = History()
        self.error: str | None = None
        self.steps_taken = 0  # by this session's thread, for speed figures
        self._playing = threading.Event()
        self._stop = threading.Event()
        self._listeners: list[Listener] = []
        self._held: dict[int, np.ndarray] = {}
        self._last_metrics = 0.0
        self._undo: tuple[str, bytes] | None = None  # what the last undoable action was
        self.snapshots: dict[str, Snapshot] = {}  # kept variants, by name, in order
        self._thread: threading.Thread | None = None
        if not paused:
            self._playing.set()
        self.record_metrics()

    # -- listeners ----------------------------------------------------------------------------

    def listen(self, listener: Listener) -> None:
        """Call ``listener(event)`` on "reset", "replaced" (an undo), "paused", "playing",
        "error" and "step"."""
        self._listeners.append(listener)

    def unlisten(self, listener: Listener) -> None:
        """Stop calling ``listener`` (one that ``listen`` added; else nothing)."""
        if listener in self._listeners:
            self._listeners.remove(listener)

    def _emit(self, event: str) -> None:
        for listener in tuple(self._listeners):
            listener(event)

    # -- the simulation thread ----------------------------------------------------------------

    def start(self) -> None:
        """Start the simulation thread (idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="zora-simulation",
                                            daemon=True)
            self._thread.start()

    def close(self) -> None:
        """Stop the simulation thread and wait for it."""
        self._stop.set()
        self._playing.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
            self._thread = None

    def _loop(self) -> None:
        while not self._stop.is_set():
            if not self._playing.wait(timeout=0.2):
                continue
            if self._stop.is_set():
                break
            self._advance(self.steps_per_frame)
            time.sleep(0)  # let the GUI threads take the lock between batches

    def _advance(self, steps: int) -> bool:
        with self.lock:
            model = self.model
            try:
                for _ in range(steps):
                    model.step()
                    self.steps_taken += 1
            except (SimulationDiverged, ModelDegenerate) as exc:
                self.error = str(exc)
                self._playing.clear()
                self._emit("error")
                return False
            now = time.perf_counter()
            if now - self._last_metrics >= self.metrics_every:
                self.record_metrics()
        return True

    def record_metrics(self) -> None:
        """Append the model's current metrics to the history."""
        with self.lock:
            self.history.record(self.model.metrics())
            self._last_metrics = time.perf_counter()

    # -- run controls -------------------------------------------------------------------------

    @property
    def playing(self) -> bool:
        return self._playing.is_set() and not self._stop.is_set()

    def play(self) -> None:
        """Run; refused (``error`` says why, an "error" event) if the step is too long."""
        self.error = None
        if not self._step_ok():
            return
        self._playing.set()
        self._emit("playing")

    def _step_ok(self) -> bool:
        """Whether the model's time step is short enough to run (``Model.check_step``);
        if not, ``error`` says why and listeners hear "error"."""
        with self.lock:
            try:
                self.model.check_step()
            except UnstableStep as exc:
                self.error = str(exc)
                self._emit("error")
                return False
        return True

    def pause(self) -> None:
        self._playing.clear()
        with self.lock:  # returns once the batch in progress is done
            self.record_metrics()
        self._emit("paused")

    def step(self, steps: int = 1) -> bool:
        """Pause, then take ``steps`` steps; false if the model diverged."""
        if self.playing:
            self.pause()
        if not self._step_ok():
            return False
        ok = self._advance(steps)
        self.record_metrics()
        self._emit("step")
        return ok

    def reset(self, keep_edits: bool = True) -> list[str]:
        """Pause and start again from the state the session started with; with
        ``keep_edits`` (restart with these values) the parameters edited since are set
        again on the new model, in the order they were made, else they are forgotten
        (back to the file's values). Returns the edits that no longer apply, as messages."""
        self.pause()
        refused = []
        with self.lock:
            self._load(self.initial, "<initial state>")
            if keep_edits:
                by_uid = {c.uid: c for c in self.model.walk()}
                for (uid, name), (path, value) in self.edits.items():
                    target = by_uid.get(uid)
                    try:
                        if target is None:
                            raise ValueError(f"{path} is not in the model at the start")
                        target.set_property(name, value)
                    except (ValueError, TypeError) as exc:
                        refused.append(f"{path}.{name}: {exc}")
            else:
                self.edits.clear()
            self.error = "; ".join(refused) if refused else None
            self.history.clear()
            self.record_metrics()
        self._emit("reset")
        return refused

    # -- edits --------------------------------------------------------------------------------

    def edit(self, component: Any, name: str, value: Any) -> str | None:
        """Set ``component.name = value`` between steps; the error's text, or ``None``."""
        with self.lock:
            prop = component.property_meta(name)
            if prop.readonly:
                return f"{component.label}: property {name!r} is read-only"
            old = component.get_property(name)
            try:
                setattr(component, name, value)
            except (ValueError, TypeError, AttributeError) as exc:
                return str(exc)
            try:  # a dt or a stiffness the model cannot be stepped with is put back
                self.model.check_step()
            except UnstableStep as exc:
                setattr(component, name, old)
                return str(exc)
            # a tree component's edit is kept for a restart (a bulk member's is not: its
            # index may name another body by then)
            if component is self.model or (component.model is self.model
                                           and not isinstance(component.parent, Bulk)):
                key = (component.uid, name)
                self.edits.pop(key, None)
                self.edits[key] = (component.path, component.get_property(name))
        return None

    def _load(self, data: bytes, source: str) -> None:
        """Put the model a saved state describes in place of the running one (under the
        lock): nothing is held any more, and nothing is left to undo."""
        self.model = loads(data, source)
        self._held.clear()
        self._undo = None

    def checkpoint(self, action: str) -> None:
        """Keep the model's whole state before ``action`` (a drag, a pin), for one undo."""
        with self.lock:
            self._undo = (action, to_bytes(self.model))

    @property
    def undoable(self) -> str | None:
        """The action ``undo`` would take back, or None."""
        return None if self._undo is None else self._undo[0]

    def undo(self) -> str | None:
        """Put the model back as it was before the last drag or pin (exactly: the state
        is reloaded); returns what was undone, or None if there is nothing to undo. The
        run goes on (or stays paused) as it was."""
        with self.lock:
            if self._undo is None:
                return None
            action, data = self._undo
            self._load(data, f"<before {action}>")
        self._emit("replaced")
        return action

    def keep(self, name: str = "") -> Snapshot:
        """Keep the model's state now as a named variant (``variant 1``, ... if no name;
        the same name replaces it)."""
        name = name.strip() or f"variant {len(self.snapshots) + 1}"
        with self.lock:
            shot = Snapshot(name, to_bytes(self.model), dict(self.model.metrics()),
                            dict(self.edits))
        self.snapshots.pop(name, None)
        self.snapshots[name] = shot
        return shot

    def restore(self, name: str) -> None:
        """Go back to the variant kept as ``name`` (its state exactly, and its edits for a
        restart); the run stays paused or playing as it was."""
        shot = self.snapshots.get(name)
        if shot is None:
            raise KeyError(f"no variant called {name!r}: kept are {', '.join(self.snapshots)}")
        with self.lock:
            self._load(shot.data, f"<variant {name}>")
            self.edits = dict(shot.edits)
        self._emit("replaced")

    def pin(self, body_ids: Any) -> None:
        """Fix bodies where they are now (a drag dropped with shift held)."""
        ids = np.atleast_1d(np.asarray(body_ids, dtype=np.int64))
        with self.lock:
            self.model.world.fix(ids)

    def hold(self, body_ids: Any, positions: Any) -> None:
        """Hold bodies at ``positions`` (m) until ``release`` (dragging)."""
        ids = np.atleast_1d(np.asarray(body_ids, dtype=np.int64))
        pos = np.asarray(positions, dtype=np.float64).reshape(len(ids), 3)
        if not np.all(np.isfinite(pos)):
            return
        with self.lock:
            world = self.model.world
            alive = world.bodies.alive(ids)
            if alive.any():
                world.hold(ids[alive], pos[alive])
                for i, p in zip(ids[alive].tolist(), pos[alive], strict=True):
                    self._held[i] = p

    def release(self, body_ids: Any | None = None) -> None:
        """Release held bodies (all of them if ``body_ids`` is None)."""
        with self.lock:
            ids = (np.array(list(self._held), dtype=np.int64) if body_ids is None
                   else np.atleast_1d(np.asarray(body_ids, dtype=np.int64)))
            self.model.world.release(ids)
            for i in ids.tolist():
                self._held.pop(i, None)

    @property
    def held(self) -> list[int]:
        """Ids of the bodies held now."""
        return list(self._held)
