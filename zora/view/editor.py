"""The property editor's contents, generated from Property metadata (no GUI code here).

``fields(component)`` lists one ``Field`` per property of the component's class, in
declaration order, with the widget it needs, its unit, range and step. Every class a user
derives gets an editor this way without writing any GUI code. ``parse`` turns what a
widget returns into the value the property's own validation then checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.properties import Property

LONG_TEXT = 120  # strings longer than this (JSON specs) are shown, not edited


@dataclass(frozen=True)
class Field:
    """One row of the property editor.

    ``widget`` is one of ``number``, ``integer``, ``checkbox``, ``dropdown``, ``vector3``,
    ``text`` and ``reference``; ``step`` is a sensible increment for number widgets.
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
            "vec3": "vector3", "str": "text", "quat": "text", "ref": "reference"}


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
    return 10.0 ** math.floor(math.log10(span / 1000))


def display(prop: Property, value: Any) -> Any:
    """The value as its widget shows it."""
    if value is None:
        return "" if prop.kind in ("str", "ref", "quat") else value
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
    value = display(prop, component.get_property(prop.name))
    readonly = prop.readonly or prop.kind == "ref" or (
        prop.kind == "str" and isinstance(value, str) and (len(value) > LONG_TEXT
                                                            or "\n" in value))
    return Field(name=prop.name, widget=_WIDGETS[prop.kind], value=value, unit=prop.unit,
                 min=prop.min, max=prop.max, step=_step(prop, value), choices=prop.choices,
                 doc=prop.doc, readonly=readonly)


def fields(component: Component) -> list[Field]:
    """Every property of ``component``'s class as an editor row, in declaration order."""
    return [field(component, prop) for prop in component.properties().values()]


def parse(prop: Property, shown: Any) -> Any:
    """What a widget returned, as a value for ``prop`` (validation is the property's job)."""
    if prop.kind == "quat" and isinstance(shown, str):
        try:
            return [float(x) for x in shown.replace(",", " ").split()]
        except ValueError:
            raise ValueError(f"{prop.name}: expected four numbers, got {shown!r}") from None
    if prop.kind == "vec3":
        return np.asarray(shown, dtype=float)
    if prop.kind == "int" and isinstance(shown, float) and shown.is_integer():
        return int(shown)
    return shown
