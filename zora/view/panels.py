"""The GUI panels: run controls, model tree, property editor, metrics plots, files.

Every panel is built from the model and its Property metadata; none knows an application.
Values flow one way per direction: edits go through ``Session.edit`` (the Python API's
validation; a refused value shows the reason and the widget returns to the model's
value), and ``refresh()`` brings the widgets up to date with the running model.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.group import Group
from zora.physics.bodies import ParticleGroup
from zora.view import editor
from zora.view.session import Session


def serialised(method: Callable[..., Any]) -> Callable[..., Any]:
    """Run a panel's method under the panel's own lock: the frame thread refreshes while a
    click's callback or a direct caller may show or refresh too, and viser's folders
    refuse to be entered from two threads at once."""
    @functools.wraps(method)
    def run(self: Any, *args: Any, **kwargs: Any) -> Any:
        # dict.setdefault is atomic: two threads asking first get the same lock
        lock = self.__dict__.setdefault("_serial", threading.RLock())
        with lock:
            return method(self, *args, **kwargs)

    return run

BIG_GROUP = 12  # groups with more members are shown as counts; pick members by index


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


class RunPanel:
    """Play / pause, step, reset, steps per frame, dt, and a status line."""

    def __init__(self, gui: Any, session: Session) -> None:
        self.session = session
        with gui.add_folder("Run"):
            self.play = gui.add_button("Pause" if session.playing else "Play",
                                       icon=None)
            self.step = gui.add_button("Step")
            # Restart: from the first state with the values edited since; back to the
            # file's values: from the first state, every edit forgotten
            self.reset = gui.add_button("Restart")
            self.file_values = gui.add_button("Back to the file's values")
            self.spf = gui.add_number("steps per frame", session.steps_per_frame, min=1,
                                      max=10000, step=1)
            self.dt = gui.add_number("dt [s]", float(session.model.dt), min=1e-7, max=10.0,
                                     step=1e-4)
            self.status = gui.add_markdown("")
        self.play.on_click(lambda _: self._toggle())
        self.step.on_click(lambda _: session.step(1))
        self.reset.on_click(lambda _: session.reset(keep_edits=True))
        self.file_values.on_click(lambda _: session.reset(keep_edits=False))
        self.spf.on_update(self._steps_per_frame)
        self.dt.on_update(self._dt)
        self._last = (time.perf_counter(), session.steps_taken)
        self.rate = 0.0

    def _toggle(self) -> None:
        if self.session.playing:
            self.session.pause()
        else:
            self.session.play()

    def _steps_per_frame(self, event: Any) -> None:
        if event.client is not None:
            self.session.steps_per_frame = max(1, int(self.spf.value))

    def _dt(self, event: Any) -> None:
        if event.client is None:
            return
        error = self.session.edit(self.session.model, "dt", float(self.dt.value))
        if error:
            self.session.error = error
            self.dt.value = float(self.session.model.dt)

    @serialised
    def refresh(self) -> None:
        s = self.session
        now = time.perf_counter()
        t0, n0 = self._last
        if now - t0 >= 0.5:
            self.rate = (s.steps_taken - n0) / (now - t0)
            self._last = (now, s.steps_taken)
        label = "Pause" if s.playing else "Play"
        if self.play.label != label:
            self.play.label = label
        m = s.model
        if abs(self.dt.value - m.dt) > 1e-15:
            self.dt.value = float(m.dt)
        text = (f"**t** = {m.time:.3f} s · **step** {m.step_count} · "
                f"{self.rate:.0f} steps/s")
        phases = m.phases()
        if phases:
            text += " · " + ", ".join(f"**{name}**: {phase}" for name, phase in phases.items())
        if s.error:
            text += f"\n\n**Error:** {s.error}"
        if self.status.content != text:
            self.status.content = text


class PropertyPanel:
    """The property editor of the selected component, generated from its metadata."""

    def __init__(self, gui: Any, session: Session) -> None:
        self.gui = gui
        self.session = session
        self.component: Component | None = None
        self.folder = gui.add_folder("Properties")
        with self.folder:
            self.title = gui.add_markdown("Select a component in the tree or in the 3D view.")
            self.message = gui.add_markdown("")
        self.widgets: dict[str, Any] = {}
        self._touched: dict[str, float] = {}

    @serialised
    def show(self, component: Component | None) -> None:
        """Rebuild the editor for ``component``."""
        for handle in self.widgets.values():
            handle.remove()
        self.widgets = {}
        self.component = component
        self.message.content = ""
        if component is None:
            self.title.content = "Select a component in the tree or in the 3D view."
            return
        count = f" · {len(component)} members" if isinstance(component, Group) else ""
        self.title.content = f"**{component.path}** ({type(component).__name__}{count})"
        with self.session.lock:
            rows = editor.fields(component)
        with self.folder:
            for row in rows:
                handle = self._widget(row)
                if handle is not None:
                    self.widgets[row.name] = handle
                    if not row.readonly:
                        handle.on_update(self._edited(row.name))

    def _widget(self, row: editor.Field) -> Any:
        gui, hint = self.gui, row.doc or None
        disabled = row.readonly
        if row.widget in ("number", "integer"):
            if row.value is None:
                return None
            return gui.add_number(row.label, row.value, min=row.min, max=row.max,
                                  step=row.step, disabled=disabled, hint=hint)
        if row.widget == "checkbox":
            return gui.add_checkbox(row.label, bool(row.value), disabled=disabled, hint=hint)
        if row.widget == "dropdown":
            return gui.add_dropdown(row.label, list(row.choices), initial_value=row.value,
                                    disabled=disabled, hint=hint)
        if row.widget == "vector3":
            if row.value is None:
                return None
            lo = None if row.min is None else (row.min,) * 3
            hi = None if row.max is None else (row.max,) * 3
            return gui.add_vector3(row.label, row.value, min=lo, max=hi, step=row.step,
                                   disabled=disabled, hint=hint)
        text = row.value if len(str(row.value)) <= 200 else str(row.value)[:197] + "..."
        return gui.add_text(row.label, str(text), disabled=disabled, hint=hint)

    def _edited(self, name: str) -> Callable[[Any], None]:
        def apply(event: Any) -> None:
            if event.client is None or self.component is None:
                return  # our own refresh, not the user
            component = self.component
            prop = component.property_meta(name)
            handle = self.widgets[name]
            try:
                value = editor.parse(prop, handle.value)
                error = self.session.edit(component, name, value)
            except ValueError as exc:
                error = str(exc)
            self._touched[name] = time.perf_counter()
            if error:
                self.message.content = f"**Not changed:** {error}"
                with self.session.lock:
                    handle.value = editor.display(prop, component.get_property(prop.name))
            else:
                self.message.content = ""
        return apply

    @serialised
    def refresh(self) -> None:
        """Show values that changed while the simulation runs (not those being edited)."""
        component = self.component
        if component is None:
            return
        if component.removed:
            self.show(None)
            return
        now = time.perf_counter()
        with self.session.lock:
            try:
                props = {n: component.property_meta(n) for n in self.widgets}
                current = {n: editor.display(p, component.get_property(p.name))
                           for n, p in props.items()}
            except Exception:  # the component died between two frames
                return
        for name, value in current.items():
            if now - self._touched.get(name, 0.0) < 1.0:
                continue
            handle = self.widgets[name]
            if not _equal(handle.value, value):
                handle.value = value


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, tuple | list | np.ndarray) or isinstance(b, tuple | list | np.ndarray):
        return np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-9, atol=1e-12)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


class TreePanel:
    """The model tree as collapsible folders; big groups show counts and an index picker."""

    def __init__(self, gui: Any, session: Session, select: Callable[[Component], None]) -> None:
        self.gui = gui
        self.session = session
        self.select = select
        self.folder = gui.add_folder("Model tree")
        self.handles: list[Any] = []
        self.signature: tuple = ()
        self._last = 0.0

    def _shape(self) -> tuple:
        out = []

        def visit(node: Component, depth: int) -> None:
            big = isinstance(node, Group) and (len(node) > BIG_GROUP or
                                               isinstance(node, ParticleGroup))
            out.append((node.uid, depth, len(node) if isinstance(node, Group) else -1))
            if isinstance(node, Group) and not big:
                for member in node.members:
                    visit(member, depth + 1)

        visit(self.session.model, 0)
        return tuple(out)

    @serialised
    def refresh(self, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self._last < 1.0:
            return
        self._last = now
        with self.session.lock:
            shape = self._shape()
            if shape == self.signature and not force:
                return
            self.signature = shape
            for handle in reversed(self.handles):
                handle.remove()
            self.handles = []
            with self.folder:
                self._node(self.session.model, top=True)

    def _node(self, node: Component, top: bool = False) -> None:
        gui = self.gui
        kind = type(node).__name__
        if not isinstance(node, Group):
            button = gui.add_button(f"{node.name} · {kind}")
            button.on_click(lambda _, n=node: self.select(n))
            self.handles.append(button)
            return
        count = len(node)
        folder = gui.add_folder(f"{node.name} · {kind} · {count}", expand_by_default=top)
        self.handles.append(folder)
        with folder:
            button = gui.add_button(f"select {node.name}")
            button.on_click(lambda _, n=node: self.select(n))
            if count > BIG_GROUP or isinstance(node, ParticleGroup):
                index = gui.add_number("member #", 0, min=0, max=max(count - 1, 0), step=1)
                pick = gui.add_button("select member")

                def pick_member(_: Any, group: Group = node, box: Any = index) -> None:
                    with self.session.lock:
                        i = int(box.value)
                        members = group if isinstance(group, ParticleGroup) else group.members
                        if 0 <= i < len(group):
                            self.select(members[i])

                pick.on_click(pick_member)
            else:
                for member in node.members:
                    self._node(member)


class PlotPanel:
    """Live plots of the model's metrics: one chosen metric over simulated time (s), on a log
    scale when its positive values span more than two decades; cleared on reset."""

    def __init__(self, gui: Any, session: Session) -> None:
        self.gui = gui
        self.session = session
        self.folder = gui.add_folder("Metrics", expand_by_default=False)
        with self.folder:
            self.choice = gui.add_dropdown("plot", ["kinetic_energy_J"],
                                           initial_value="kinetic_energy_J")
            self.plot: Any = None
            self.table = gui.add_markdown("")
        self._key = ""
        self._log = False
        self._last = 0.0

    @serialised
    def refresh(self) -> None:
        now = time.perf_counter()
        if now - self._last < 0.5:
            return
        self._last = now
        history = self.session.history
        with self.session.lock:
            keys = sorted(k for k in history.columns if k != "time_s")
            x = history.series("time_s")
            key = self.choice.value
            y = history.series(key)
            latest = {k: history.columns[k][-1] for k in keys if len(history.columns[k])}
        if list(self.choice.options) != keys and keys:
            self.choice.options = keys
            if key not in keys:
                self.choice.value = key = keys[0]
                y = history.series(key)
        if len(x) < 2:  # a new run (after a reset): no old curve stays
            if self.plot is not None:
                self.plot.remove()
                self.plot = None
            return
        finite = y[np.isfinite(y)]
        log = bool(finite.size and finite.min() > 0 and finite.max() > 100 * finite.min())
        data = (x, np.nan_to_num(y, nan=0.0))
        if self.plot is None or key != self._key or log != self._log:
            if self.plot is not None:
                self.plot.remove()
            with self.folder:
                self.plot = self.gui.add_uplot(
                    data, ({"label": "simulated time (s)"},
                           {"label": key, "stroke": "#3a7bd5"}),
                    scales=plot_scales(log), aspect=1.6, order=1.5)
            self._key, self._log = key, log
        else:
            self.plot.data = data
        rows = "\n".join(f"| {k} | {_fmt(v)} |" for k, v in latest.items())
        self.table.content = f"| metric | now |\n|---|---|\n{rows}"


def plot_scales(log: bool) -> dict[str, dict[str, Any]]:
    """uPlot scales: x is simulated seconds (not a date, uPlot's default), y linear or
    logarithmic."""
    return {"x": {"time": False}, "y": {"distr": 3, "log": 10} if log else {"distr": 1}}


class FilePanel:
    """Save the state (XML) and export to the formats ``zora export`` knows."""

    def __init__(self, gui: Any, session: Session, notify: Callable[[str], None]) -> None:
        from zora.io.exporters import formats_for

        self.session = session
        self.notify = notify
        name = session.model.name or "model"
        # only the formats that apply to this model, each file named with its ending
        self.suffixes = {fmt: e.suffix for fmt, e in formats_for(session.model).items()}
        with gui.add_folder("Save and export", expand_by_default=False):
            self.path = gui.add_text("state file", f"{name}-state.xml")
            save = gui.add_button("Save state")
            fmts = list(self.suffixes)
            self.format = gui.add_dropdown("format", fmts, initial_value=fmts[0])
            self.out = gui.add_text("export file", f"{name}{self.suffixes[fmts[0]]}")
            export = gui.add_button("Export")
        save.on_click(lambda event: self.save(self.path.value, event.client))
        export.on_click(lambda event: self.export(self.format.value, self.out.value,
                                                  event.client))
        self.format.on_update(lambda _: setattr(self.out, "value", self.file_name(
            self.out.value, self.format.value)))

    def file_name(self, current: str, fmt: str) -> str:
        """``current`` with the ending of format ``fmt`` (``pavilion.obj`` ->
        ``pavilion.dxf`` for frames-dxf)."""
        stem = current
        for suffix in sorted(set(self.suffixes.values()), key=len, reverse=True):
            if stem.endswith(suffix):
                stem = stem[: -len(suffix)]
                break
        return f"{stem}{self.suffixes[fmt]}"

    def save(self, path: str, client: Any = None) -> str:
        """Write the state to ``path`` (and offer it to the browser); returns a message."""
        from zora.io import save, to_bytes

        try:
            with self.session.lock:
                data = to_bytes(self.session.model)
                save(self.session.model, path)
        except (OSError, ValueError) as exc:
            message = f"could not save {path}: {exc}"
        else:
            message = f"saved {path} (step {self.session.model.step_count})"
            if client is not None:
                client.send_file_download(Path(path).name, data)
        self.notify(message)
        return message

    def export(self, fmt: str, path: str, client: Any = None) -> str:
        from zora.io.exporters import export

        try:
            with self.session.lock:
                export(self.session.model, fmt, path)
        except (OSError, ValueError, KeyError) as exc:
            message = f"could not export {path}: {exc}"
        else:
            message = f"exported {path} ({fmt})"
            if client is not None:
                client.send_file_download(Path(path).name, Path(path).read_bytes())
        self.notify(message)
        return message
