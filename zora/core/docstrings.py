"""The "Properties:" section every component class's docstring ends with, from the
Property metadata (``help(zora.Spring)``); ``describe.py`` uses the same facts for
``zora info``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from zora.core.properties import Property


def facts(kind: str, unit: str, low: float | None, high: float | None,
          choices: Any, readonly: bool, default: str | None = None) -> str:
    """``kind, unit, range[, default ...][, read-only]`` (the parts that apply)."""
    parts = [kind]
    if unit:
        parts.append(unit)
    if choices:
        parts.append("one of " + ", ".join(choices))
    elif low is not None or high is not None:
        parts.append(f"{'' if low is None else f'{low:g}'}.."
                     f"{'' if high is None else f'{high:g}'}")
    if default is not None:
        parts.append(default)
    if readonly:
        parts.append("read-only")
    return ", ".join(parts)


def property_line(prop: Property) -> str:
    """One line: ``name (kind, unit, range, default ...): doc``."""
    default = f"default {prop.default!r}" if prop.default is not None and \
        prop.field is None else None
    doc = f": {prop.doc}" if prop.doc else ""
    facts_text = facts(prop.kind_text, prop.unit, prop.min, prop.max, prop.choices,
                       prop.readonly, default)
    return f"{prop.name} ({facts_text}){doc}"


def properties_section(cls: type) -> str:
    """The "Properties:" section a component class's docstring ends with."""
    props = [p for name, p in cls._props.items() if name != "name"]
    if not props:
        return ""
    lines = "\n".join(f"    {property_line(p)}" for p in props)
    return f"\n\nProperties:\n{lines}\n"
