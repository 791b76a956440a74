"""The property editor's contents, generated from Property metadata (no GUI code here).

``fields(component)`` lists one ``Field`` per property of the component's class, in
declaration order, with the widget it needs, its unit, range and step. Every class a user
derives gets an editor this way without writing any GUI code. ``parse`` turns what a
widget returns into the value the property's own validation then checks.

A number with a range a slider can cover (at most three decades, stepping at a thousandth
of the range or at the value's third digit, whichever is finer, in at most 100,000 steps)
is a slider with its number beside it; any other number is a text
box read exactly, so ``1e9`` is a billion and ``2.5e-4`` keeps its exponent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.describe import array_summary
from zora.core.properties import Property

LONG_TEXT = 120  # strings longer than this (JSON specs) are shown, not edited


@dataclass(frozen=True)
class Field:
    """One row of the property editor.

    ``widget`` is one of ``slider``, ``number``, ``integer`` (numbers typed as text),
    ``checkbox``, ``dropdown``, ``vector3``, ``text`` and ``reference``; ``step`` is a
    sensible increment for number widgets (a slider's step).
    """

    name: str
    widget: str
    value: Any
    unit: str
    min: float | None
    max: float | None
    step: float | None
    choices: tuple[str, ...]
    doc: str
    readonly: bool

    @property
    def label(self) -> str:
        """The name with its unit, as shown next to the widget."""
        return f"{self.name} [{self.unit}]" if self.unit else self.name


_WIDGETS = {"float": "number", "int": "integer", "bool": "checkbox", "choice": "dropdown",
            "vec3": "vector3", "str": "text", "quat": "text", "ref": "reference",
            "array": "text"}


def _step(prop: Property, value: Any) -> float | None:
    if prop.kind == "int":
        return 1
    if prop.kind not in ("float", "vec3"):
        return None
    lo, hi = prop.min, prop.max
    if lo is not None and hi is not None and hi > lo:
        span = hi - lo
    else:
        arr = np.abs(np.atleast_1d(np.asarray(value, dtype=float))) if value is not None else []
        span = float(np.max(arr)) * 10 if len(arr) and np.max(arr) > 0 else 1.0
    return _thousandth(span)


def _thousandth(span: float) -> float:
    """A power of ten about a thousandth of ``span`` (a widget's step)."""
    return 10.0 ** math.floor(math.log10(span / 1000))


#: the most positions a slider may have; a finer number is typed
SLIDER_POSITIONS = 100_000


def slider_step(prop: Property, value: Any) -> float | int | None:
    """The step of a slider for ``prop`` at ``value``, or None if a slider cannot serve it
    (no finite range, more than three decades, or a step too fine to drag)."""
    if prop.kind not in ("float", "int") or prop.min is None or prop.max is None:
        return None
    lo, hi = float(prop.min), float(prop.max)
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo) or value is None:
        return None
    v = float(value)
    if not lo <= v <= hi or (lo > 0 and hi / lo > 1000.0):
        return None
    if prop.kind == "int":
        return 1 if hi - lo <= SLIDER_POSITIONS else None
    step = _thousandth(hi - lo)
    if v != 0:  # three significant digits of the value
        step = min(step, 10.0 ** (math.floor(math.log10(abs(v))) - 2))
    return step if (hi - lo) / step <= SLIDER_POSITIONS * (1 + 1e-9) else None


def number_text(value: float | int) -> str:
    """A number as a text box shows it: every digit that matters, exponents kept."""
    return str(int(value)) if isinstance(value, int | np.integer) else f"{float(value):.12g}"


def display(prop: Property, value: Any, widget: str = "") -> Any:
    """The value as its widget (``Field.widget``) shows it."""
    if value is None:
        return "" if prop.kind in ("str", "ref", "quat", "array") or widget in (
            "number", "integer") else value
    if prop.kind == "array":
        return array_summary(value)
    if widget in ("number", "integer"):
        return number_text(int(value) if prop.kind == "int" else float(value))
    if prop.kind == "vec3":
        return tuple(float(x) for x in value)
    if prop.kind == "quat":
        return " ".join(f"{float(x):.6g}" for x in value)
    if prop.kind == "ref":
        return value.path
    if prop.kind == "int":
        return int(value)
    if prop.kind == "float":
        return float(value)
    return value


def field(component: Component, prop: Property) -> Field:
    """The editor row for one property of ``component``."""
    return _row(prop, component.get_property(prop.name))


def _row(prop: Property, raw: Any) -> Field:
    widget, step = _WIDGETS[prop.kind], _step(prop, raw)
    slide = slider_step(prop, raw)
    if slide is not None:
        widget, step = "slider", slide
    value = display(prop, raw, widget)
    readonly = prop.readonly or prop.kind in ("ref", "array") or (
        prop.kind == "str" and isinstance(value, str) and (len(value) > LONG_TEXT
                                                            or "\n" in value))
    return Field(name=prop.name, widget=widget, value=value, unit=prop.unit,
                 min=prop.min, max=prop.max, step=step, choices=prop.choices,
                 doc=prop.doc, readonly=readonly)


def fields(component: Component) -> list[Field]:
    """Every property of ``component``'s class as an editor row, in declaration order
    (bulk state, ``array`` properties, as its shape and range, if the component has it)."""
    rows = []
    for prop in component.properties().values():
        raw = component.get_property(prop.name)  # read once: an array may be large
        if prop.kind != "array" or raw is not None:
            rows.append(_row(prop, raw))
    return rows


def parse(prop: Property, shown: Any) -> Any:
    """What a widget returned, as a value for ``prop`` (validation is the property's job)."""
    if prop.kind == "quat" and isinstance(shown, str):
        try:
            return [float(x) for x in shown.replace(",", " ").split()]
        except ValueError:
            raise ValueError(f"{prop.name}: expected four numbers, got {shown!r}") from None
    if prop.kind == "vec3":
        return np.asarray(shown, dtype=float)
    if prop.kind in ("float", "int") and isinstance(shown, str):
        try:
            number = float(shown.strip().replace("_", ""))
        except ValueError:
            raise ValueError(f"{prop.name}: {shown.strip()!r} is not a number") from None
        if prop.kind == "float":
            return number
        if not number.is_integer():
            raise ValueError(f"{prop.name}: {shown.strip()!r} is not a whole number")
        return int(number)
    if prop.kind == "int" and isinstance(shown, float) and shown.is_integer():
        return int(shown)
    return shown
