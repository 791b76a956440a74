"""What a component class and a model say about themselves: properties with kind, unit,
range, default or current value, and docs; for class docstrings, ``help()`` and
``zora info MODEL``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.docstrings import facts
from zora.core.group import Group


def _value(value: Any) -> Any:
    if isinstance(value, Component):
        return value.path
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list | tuple) and len(value) > 12:
        return f"<{len(value)} values>"
    return value


def array_summary(value: np.ndarray) -> str:
    """An array property as people read it: its shape and range, not its values
    (``"324 x 4: 0 to 325"``)."""
    shape = " x ".join(str(n) for n in value.shape)
    if value.size == 0:
        return f"{shape}: empty"
    if value.dtype == np.bool_:
        return f"{shape}: {int(value.sum())} true"
    return f"{shape}: {value.min().item():.4g} to {value.max().item():.4g}"


def describe_component(component: Component) -> dict[str, Any]:
    """Path, type, first docstring line and every property (kind, unit, min, max, value,
    doc, read-only) of ``component``; ``members`` for groups, and a group of many
    members of one type lists the first and counts the rest."""
    doc = (type(component).__doc__ or "").strip().splitlines()
    out: dict[str, Any] = {"path": component.path, "type": type(component).__name__,
                           "doc": doc[0] if doc else "", "properties": []}
    for name, prop in component._props.items():
        if name == "name":
            continue
        try:
            raw = component._prop_get(prop)
        except Exception:  # a value the component cannot give now (not attached)
            raw = None
        if prop.kind == "array" and raw is None:
            continue  # bulk state the component does not have (per pair, no group)
        value = array_summary(raw) if prop.kind == "array" else _value(raw)
        out["properties"].append({"name": name, "kind": prop.kind_text, "unit": prop.unit,
                                  "min": prop.min, "max": prop.max,
                                  "choices": list(prop.choices) or None, "value": value,
                                  "doc": prop.doc, "readonly": prop.readonly})
    if isinstance(component, Group):
        members = list(component.members)
        kinds = {type(m) for m in members}
        if len(members) > 3 and len(kinds) == 1:
            out["members"] = [describe_component(members[0])]
            out["more_members"] = len(members) - 1
        else:
            out["members"] = [describe_component(m) for m in members]
    count = getattr(component, "__len__", None)
    if count is not None and not isinstance(component, Group):
        out["count"] = len(component)
    return out


def format_component(info: dict[str, Any], indent: int = 0) -> list[str]:
    """``describe_component``'s answer as indented text lines."""
    pad = "  " * indent
    count = f" ({info['count']})" if "count" in info else ""
    lines = [f"{pad}{info['path']} · {info['type']}{count}"
             + (f" — {info['doc']}" if info["doc"] else "")]
    for p in info["properties"]:
        said = facts(p["kind"], p["unit"], p["min"], p["max"], p["choices"], p["readonly"])
        doc = f"  {p['doc']}" if p["doc"] else ""
        value = p["value"]
        shown = f"{value:.6g}" if isinstance(value, float) else \
            value if p["kind"].startswith("array") else repr(value)
        if len(shown) > 60:
            shown = shown[:56] + " ..."
        lines.append(f"{pad}    {p['name']} = {shown}  ({said}){doc}")
    for member in info.get("members", []):
        lines.extend(format_component(member, indent + 1))
    if info.get("more_members"):
        lines.append(f"{pad}  ... and {info['more_members']} more of the same type")
    return lines
