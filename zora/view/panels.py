"""The GUI panels: run controls, model tree, property editor, metrics plots, files.

Every panel is built from the model and its Property metadata; none knows an application.
Values flow one way per direction: edits go through ``Session.edit`` (the Python API's
validation; a refused value shows the reason and the widget returns to the model's
value), and ``refresh()`` brings the widgets up to date with the running model.
"""

from __future__ import annotations

import functools
import json
import math
import threading
import time
from collections.abc import Callable
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.group import Group
from zora.view import editor
from zora.view.names import tree_path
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

TYPING_PAUSE = 0.6  # seconds a typed number must rest before it is set
STATUS_EVERY = 0.25  # seconds between two updates of the running figures in the status line


class Typing:
    """Numbers typed key by key ("1", "1e", "1e9") into text boxes: each is set only once
    it has rested ``TYPING_PAUSE`` seconds (or when the editor moves on)."""

    def __init__(self) -> None:
        self.pending: dict[str, tuple[Any, float]] = {}  # box -> (what it says, when)

    def typed(self, box: str, value: Any) -> None:
        self.pending[box] = (value, time.perf_counter())

    def __contains__(self, box: str) -> bool:
        return box in self.pending

    def rested(self, everything: bool = False) -> list[tuple[str, Any]]:
        """The boxes whose text has rested (all of them with ``everything``), taken out."""
        now = time.perf_counter()
        done = [(box, value) for box, (value, at) in self.pending.items()
                if everything or now - at >= TYPING_PAUSE]
        for box, _ in done:
            del self.pending[box]
        return done


def edit_shown(session: Session, component: Component, name: str, shown: Any) -> str | None:
    """Set what a widget shows (parsed for the property) on ``component`` through the
    session; the reason it was refused, or None."""
    try:
        return session.edit(component, name, editor.parse(component.property_meta(name),
                                                           shown))
    except ValueError as exc:
        return str(exc)


def _same(shown: Any, value: Any) -> bool:
    """Whether a widget shows exactly the value it was given (numbers as numbers)."""
    try:
        return bool(np.array_equal(np.asarray(shown), np.asarray(value)))
    except (TypeError, ValueError):
        return False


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
            self.undo = gui.add_button("Undo", disabled=True,
                                       hint="put the model back as it was before the last "
                                            "drag (shift-drag pins what it drops)")
            self.spf = gui.add_slider("steps per frame", 1, 200, 1,
                                      min(max(session.steps_per_frame, 1), 200))
            # typed as text and read exactly (1e-4 keeps its exponent)
            self.dt = gui.add_text("dt [s]", editor.number_text(float(session.model.dt)),
                                   hint="time step (1e-07 to 10 s)")
            self.status = gui.add_markdown("")
        self.play.on_click(lambda _: self._toggle())
        self.step.on_click(lambda _: session.step(1))
        self.reset.on_click(lambda _: session.reset(keep_edits=True))
        self.file_values.on_click(lambda _: session.reset(keep_edits=False))
        self.undo.on_click(lambda _: session.undo())
        self.spf.on_update(self._steps_per_frame)
        self.dt.on_update(self._dt)
        self._last = (time.perf_counter(), session.steps_taken)
        self._news: tuple[Any, ...] = ()  # the phases and error last shown
        self._status_at = 0.0  # when the status text was last sent (perf_counter s)
        self._typing = Typing()  # dt as it is typed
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
        if event.client is not None:
            self._typing.typed("dt", self.dt.value)

    def _apply_dt(self, shown: str) -> None:
        error = edit_shown(self.session, self.session.model, "dt", shown)
        if error:
            self.session.error = f"dt not changed: {error}"
        elif self.session.error and self.session.error.startswith("dt not changed"):
            self.session.error = None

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
        action = s.undoable
        undo = "Undo" if action is None else f"Undo {action}"
        if self.undo.label != undo:
            self.undo.label = undo
            self.undo.disabled = action is None
        m = s.model
        for _, shown in self._typing.rested():
            self._apply_dt(shown)
        if "dt" not in self._typing and self.dt.value != editor.number_text(float(m.dt)):
            self.dt.value = editor.number_text(float(m.dt))
        text = (f"**t** = {m.time:.3f} s · **step** {m.step_count} · "
                f"{self.rate:.0f} steps/s")
        phases = m.phases()
        if phases:
            text += " · " + ", ".join(f"**{name}**: {phase}" for name, phase in phases.items())
        if s.error:
            text += f"\n\n**Error:** {s.error}"
        # a step while paused, a change of phase or an error is shown at once; the running
        # figures (time, step, speed) at most every STATUS_EVERY: each new text is a page
        # update a browser that renders in software pays for, and nobody reads 30 a second
        news = (tuple(phases.items()), s.error)
        if self.status.content != text and (not s.playing or news != self._news or
                                            now - self._status_at >= STATUS_EVERY):
            self.status.content = text
            self._news, self._status_at = news, now


class ViewPanel:
    """The camera's views (fit, top, front, side, perspective), whether it follows the
    model, the ground grid's scale and a legend for every colour the renderers use."""

    VIEWS = ("Fit", "Top", "Front", "Side", "Perspective")

    def __init__(self, gui: Any, look: Callable[[str, Any], None],
                 set_follow: Callable[[bool], None]) -> None:
        self.gui = gui
        with gui.add_folder("View"):
            self.views = gui.add_button_group("camera", self.VIEWS)
            self.follow = gui.add_checkbox(
                "frame as it grows", True,
                hint="the camera keeps the whole model in view until you move it")
            self.scale_text = gui.add_markdown("")
            self.legend_html = gui.add_html("")
        self.views.on_click(lambda event: look(event.target.value.lower(), event.client))
        self.follow.on_update(lambda event: event.client is not None
                              and set_follow(bool(self.follow.value)))

    def scale(self, cell: float) -> None:
        """Say how big the ground grid's cells are (m)."""
        from zora.view.camera import length_text

        text = f"Ground grid: cells of **{length_text(cell)}**, lines every " \
               f"{length_text(cell * 5)}"
        if self.scale_text.content != text:
            self.scale_text.content = text

    def legend(self, renderers: list[Any]) -> None:
        """One swatch per colour a drawn renderer uses, under the renderer's label."""
        rows = []
        for r in renderers:
            entries = r.legend()
            if not entries:
                continue
            rows.append(f"<div style='margin-top:4px;font-weight:600'>{escape(r.label)}</div>")
            rows.extend(
                f"<div style='display:flex;align-items:center;gap:6px'>"
                f"<span style='display:inline-block;width:12px;height:12px;"
                f"background:rgb{tuple(int(c) for c in rgb)}'></span>{escape(text)}</div>"
                for rgb, text in entries)
        self.legend_html.content = (f"<div style='font-size:0.8em;padding:0 0.75em'>"
                                    f"{''.join(rows)}</div>")


def page_title(title: str) -> str:
    """HTML that names the browser tab ``title`` (viser's page says "Viser"; its HTML
    element runs no scripts, but an image that fails to load runs its error handler)."""
    return (f"<img alt='' style='display:none' src='data:,' "
            f"onerror='document.title={escape(json.dumps(title), quote=True)}'>")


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
        self.kinds: dict[str, str] = {}  # property name -> Field.widget
        self._touched: dict[str, float] = {}
        self._typing = Typing()  # property name -> (component, text), typed, not yet set

    @serialised
    def show(self, component: Component | None) -> None:
        """Rebuild the editor for ``component`` (numbers still being typed are set first)."""
        for name, (owner, shown) in self._typing.rested(everything=True):
            self._apply(owner, name, shown)
        for handle in self.widgets.values():
            handle.remove()
        self.widgets = {}
        self.kinds = {}
        self.component = component
        self.message.content = ""
        if component is None:
            self.title.content = "Select a component in the tree or in the 3D view."
            return
        n = len(component) if isinstance(component, Group) else -1
        count = "" if n < 0 else f" · {n} member{'' if n == 1 else 's'}"
        with self.session.lock:
            where = tree_path(component)
        self.title.content = f"**{where}** ({type(component).__name__}{count})"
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
        self.kinds[row.name] = row.widget
        if row.widget == "slider":
            number = int if isinstance(row.step, int) else float
            return gui.add_slider(row.label, number(row.min), number(row.max), row.step,
                                  number(row.value), disabled=disabled, hint=hint)
        if row.widget in ("number", "integer"):
            # typed as text and read exactly (a number box would read 1e9 as 19)
            return gui.add_text(row.label, row.value, disabled=disabled, hint=_with_range(
                hint, row))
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
        def edited(event: Any) -> None:
            if event.client is None or self.component is None:
                return  # our own refresh, not the user
            self._touched[name] = time.perf_counter()
            if self.kinds.get(name) in ("number", "integer"):
                # a number typed key by key ("1", "1e", "1e9"): applied once it rests
                self._typing.typed(name, (self.component, self.widgets[name].value))
                return
            self._apply(self.component, name, self.widgets[name].value)
        return edited

    def _apply(self, component: Component, name: str, shown: Any) -> None:
        """Set what a widget shows on the component; a refusal says why and puts the
        model's value back into the widget."""
        if component is not self.component or name not in self.widgets:
            return  # the editor moved on to another component meanwhile
        prop = component.property_meta(name)
        handle = self.widgets[name]
        kind = self.kinds.get(name, "")
        with self.session.lock:
            now = editor.display(prop, component.get_property(prop.name), kind)
        if _same(shown, now):
            return  # the widget echoes the model's value (after a refusal): not an edit
        error = edit_shown(self.session, component, name, shown)
        self._touched[name] = time.perf_counter()
        if error:
            self.message.content = f"**Not changed:** {error}"
            handle.value = now  # refused: the model kept the value it had
        else:
            self.message.content = ""

    @serialised
    def refresh(self) -> None:
        """Apply typed numbers that rest, and show values that changed while the
        simulation runs (not those being edited)."""
        component = self.component
        if component is None:
            return
        if component.removed:
            self.show(None)
            return
        now = time.perf_counter()
        for name, (owner, shown) in self._typing.rested():
            self._apply(owner, name, shown)
        with self.session.lock:
            try:
                props = {n: component.property_meta(n) for n in self.widgets}
                current = {n: editor.display(p, component.get_property(p.name),
                                             self.kinds.get(n, ""))
                           for n, p in props.items()}
            except Exception:  # the component died between two frames
                return
        for name, value in current.items():
            if name in self._typing or now - self._touched.get(name, 0.0) < 1.0:
                continue
            handle = self.widgets[name]
            if not _equal(handle.value, value):
                handle.value = value


def _with_range(hint: str | None, row: editor.Field) -> str | None:
    """The hint, with the range the value must lie in."""
    if row.min is None and row.max is None:
        return hint
    lo = "-inf" if row.min is None else f"{row.min:g}"
    hi = "inf" if row.max is None else f"{row.max:g}"
    return f"{hint + ' ' if hint else ''}({lo} to {hi}{' ' + row.unit if row.unit else ''})"


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, tuple | list | np.ndarray) or isinstance(b, tuple | list | np.ndarray):
        return np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-9, atol=1e-12)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


NONE = "(none)"
COLOURS = ("#3a7bd5", "#d5773a")  # the first and the second metric (their targets dashed)


class PlotPanel:
    """Live plots of the model's metrics over simulated time (s): one metric, or two on
    axes of their own (left and right), each on a log scale when its positive values span
    more than two decades, with the targets the model states for them drawn dashed;
    cleared on reset."""

    def __init__(self, gui: Any, session: Session) -> None:
        self.gui = gui
        self.session = session
        self.folder = gui.add_folder("Metrics", expand_by_default=False)
        with self.folder:
            self.choice = gui.add_dropdown("plot", ["kinetic_energy_J"],
                                           initial_value="kinetic_energy_J")
            self.second = gui.add_dropdown("and", [NONE], initial_value=NONE)
            self.plot: Any = None
            self.targets_text = gui.add_markdown("")
            self.table = gui.add_markdown("")
        self._shape: tuple = ()
        self._last = 0.0

    @property
    def _log(self) -> bool:
        """Whether the first metric is drawn on a log scale now."""
        return bool(self._shape and self._shape[1][0])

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
            chosen = [k for k in (self.choice.value, self.second.value) if k in keys]
            ys = [history.series(k) for k in chosen]
            latest = {k: history.columns[k][-1] for k in keys if len(history.columns[k])}
            targets = self.session.model.targets()
        if keys and list(self.choice.options) != keys:
            self.choice.options = keys
            if self.choice.value not in keys:
                self.choice.value = keys[0]
            self.second.options = [NONE, *keys]
        if len(x) < 2 or not chosen:  # a new run (after a reset): no old curve stays
            if self.plot is not None:
                self.plot.remove()
                self.plot = None
            return
        data: list[np.ndarray] = [x]
        series: list[dict[str, Any]] = [{"label": "simulated time (s)"}]
        axes: list[dict[str, Any]] = [{"label": "simulated time (s)"}]
        logs = [_spans_decades(y) for y in ys]
        scales = plot_scales(logs[0])
        if len(logs) > 1:
            scales["y2"] = plot_scales(logs[1])["y"]
        for k, (key, y) in enumerate(zip(chosen, ys, strict=True)):
            scale, colour = ("y", "y2")[k], COLOURS[k]
            axes.append({"scale": scale, "label": key, "stroke": colour,
                         **({"side": 1, "grid": {"show": False}} if k else {})})
            data.append(np.nan_to_num(y, nan=0.0))
            series.append({"label": key, "stroke": colour, "scale": scale})
            for t in targets:
                if t.metric == key:
                    data.append(np.full(len(x), float(t.value)))
                    series.append({"label": f"target: {t}", "stroke": colour,
                                   "dash": [6, 4], "width": 1, "scale": scale})
        shape = (tuple(s["label"] for s in series), tuple(logs))
        if self.plot is None or shape != self._shape:
            if self.plot is not None:
                self.plot.remove()
            with self.folder:
                # no uPlot legend: it takes the narrow panel's width; the axes name the
                # metrics and the table below gives the figures and the targets
                self.plot = self.gui.add_uplot(
                    tuple(data), tuple(series), scales=scales, axes=tuple(axes),
                    legend={"show": False}, aspect=1.4, order=1.5)
            self._shape = shape
        else:
            self.plot.data = tuple(data)
        self.targets_text.content = targets_table(targets, latest)
        rows = "\n".join(f"| {k} | {_fmt(v)} |" for k, v in latest.items())
        self.table.content = f"| metric | now |\n|---|---|\n{rows}"


def targets_table(targets: list[Any], latest: dict[str, float]) -> str:
    """The model's targets and whether the latest figures meet them, as markdown."""
    if not targets:
        return ""
    rows = []
    for t in targets:
        met = t.met(latest)
        mark = "-" if met is None else ("met" if met else "**not yet**")
        now = latest.get(t.metric)
        rows.append(f"| {t} | {'' if now is None else _fmt(now)} | {mark} |")
    return "| target | now | |\n|---|---|---|\n" + "\n".join(rows)


def _spans_decades(y: np.ndarray) -> bool:
    """Whether a series' positive values span more than two decades (a log scale)."""
    finite = y[np.isfinite(y)]
    return bool(finite.size and finite.min() > 0 and finite.max() > 100 * finite.min())


def plot_scales(log: bool) -> dict[str, dict[str, Any]]:
    """uPlot scales: x is simulated seconds (not a date, uPlot's default), y linear or
    logarithmic."""
    return {"x": {"time": False}, "y": {"distr": 3, "log": 10} if log else {"distr": 1}}


class VariantsPanel:
    """Keep named states of the run, compare their metrics side by side, and restore or
    download any of them with one click."""

    def __init__(self, gui: Any, session: Session, notify: Callable[[str], None]) -> None:
        self.session = session
        self.notify = notify
        with gui.add_folder("Variants", expand_by_default=False):
            self.name = gui.add_text("name", "", hint="empty: variant 1, variant 2, ...")
            keep = gui.add_button("Keep this state")
            self.table = gui.add_markdown("No variant kept yet.")
            self.choice = gui.add_dropdown("variant", [NONE], initial_value=NONE)
            self.actions = gui.add_button_group("", ("Restore", "Download"))
        keep.on_click(lambda _: self.keep(self.name.value))
        self.actions.on_click(lambda event: self.act(event.target.value, self.choice.value,
                                                     event.client))

    @serialised
    def keep(self, name: str) -> str:
        """Keep the state now; returns the variant's name."""
        shot = self.session.keep(name)
        names = list(self.session.snapshots)
        self.choice.options = names
        self.choice.value = shot.name
        self.name.value = ""
        self.table.content = compare(list(self.session.snapshots.values()),
                                     self.session.model.targets())
        self.notify(f"kept {shot.name} (step {shot.metrics.get('steps', '?')})")
        return shot.name

    @serialised
    def act(self, action: str, name: str, client: Any = None) -> str:
        """``Restore`` or ``Download`` the variant ``name``; returns what was done."""
        shot = self.session.snapshots.get(name)
        if shot is None:
            message = "keep a state first" if not self.session.snapshots else \
                f"no variant called {name!r}"
        elif action == "Restore":
            self.session.restore(name)
            message = f"restored {name}"
        else:
            if client is not None:
                client.send_file_download(f"{_file_stem(name)}.xml", shot.data,
                                          save_immediately=True)
            message = f"{name}: {_file_stem(name)}.xml"
        self.notify(message)
        return message


def _file_stem(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in name).strip("-") or \
        "variant"


def compare(shots: list[Any], targets: list[Any]) -> str:
    """The variants' metrics side by side, as markdown: every metric a target names (with
    the target), then the simulated time and the model's counts."""
    if not shots:
        return "No variant kept yet."
    wanted = {t.metric: str(t) for t in targets}
    keys = list(wanted)
    keys += [k for k in ("time_s", "steps", "faces", "columns") if k in shots[0].metrics
             and k not in wanted]
    head = "| | " + " | ".join(s.name for s in shots) + " |"
    rule = "|---" * (len(shots) + 1) + "|"
    rows = []
    for k in keys:
        label = " / ".join(str(t) for t in targets if t.metric == k) or k
        cells = []
        for s in shots:
            value = s.metrics.get(k)
            met = [t.met(s.metrics) for t in targets if t.metric == k]
            flag = "" if not met or None in met else (" ✓" if all(met) else " ✗")
            cells.append(f"{_fmt(value)}{flag}" if value is not None else "-")
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join([head, rule, *rows])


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
                client.send_file_download(Path(path).name, data, save_immediately=True)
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
                client.send_file_download(Path(path).name, Path(path).read_bytes(),
                                          save_immediately=True)
        self.notify(message)
        return message
