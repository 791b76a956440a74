"""Property values and arrays as XML text, and back, exactly.

Floats are written as their shortest round-trip representation (``repr``), so they read
back bit for bit. Arrays are rows separated by newlines and values by spaces: compact,
and still readable by XSLT (EXSLT ``str:tokenize``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.hooks import Bulk
from zora.core.properties import DTYPES, Property


class DecodeError(ValueError):
    """A value in a file cannot be read as its property's kind."""


def encode_ref(target: Component) -> str:
    """``"uid"`` for a tree component, ``"uid[index]"`` for a member of a bulk group."""
    if target.uid is not None and not _is_row_handle(target):
        return str(target.uid)
    parent = target.parent
    if not isinstance(parent, Bulk) or parent.uid is None:
        raise ValueError(f"{target.label} cannot be referred to in a file")
    return f"{parent.uid}[{parent.member_index(target)}]"


def _is_row_handle(target: Component) -> bool:
    parent = target.parent
    return parent is not None and target not in parent.members


def encode(prop: Property, value: Any) -> str | None:
    """The text of ``value`` for ``prop`` (``None``: nothing to write)."""
    if value is None:
        return None
    kind = prop.kind
    if kind == "float":
        return repr(float(value))
    if kind == "int":
        return str(int(value))
    if kind == "bool":
        return "true" if value else "false"
    if kind in ("vec3", "quat"):
        return " ".join(repr(float(x)) for x in value)
    if kind == "ref":
        return encode_ref(value)
    return str(value)


def _float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise DecodeError(f"{text!r} is not a number") from None
    if not math.isfinite(x):
        raise DecodeError(f"{text!r}: NaN or infinite numbers are not allowed")
    return x


def decode(prop: Property, text: str) -> Any:
    """The value of ``prop`` written as ``text`` (refs are returned as their text)."""
    kind = prop.kind
    if kind == "float":
        return _float(text)
    if kind == "int":
        try:
            return int(text)
        except ValueError:
            raise DecodeError(f"{text!r} is not an integer") from None
    if kind == "bool":
        if text not in ("true", "false"):
            raise DecodeError(f"{text!r} is not true or false")
        return text == "true"
    if kind in ("vec3", "quat"):
        parts = text.split()
        n = 3 if kind == "vec3" else 4
        if len(parts) != n:
            raise DecodeError(f"{text!r}: expected {n} numbers")
        return np.array([_float(p) for p in parts])
    return text


def parse_ref(text: str) -> tuple[int, int | None]:
    """``"7"`` -> (7, None); ``"7[5]"`` -> (7, 5)."""
    head, sep, tail = text.partition("[")
    try:
        uid = int(head)
        index = int(tail.rstrip("]")) if sep else None
    except ValueError:
        raise DecodeError(f"{text!r} is not a reference (id or id[index])") from None
    if uid < 0 or (index is not None and index < 0):
        raise DecodeError(f"{text!r} is not a reference (id or id[index])")
    return uid, index


def encode_array(arr: np.ndarray) -> tuple[dict[str, str], str]:
    """Attributes and text of an array element."""
    arr = np.asarray(arr)
    if arr.dtype == np.bool_:
        dtype, flat = "bool", ["1" if x else "0" for x in arr.ravel().tolist()]
    elif np.issubdtype(arr.dtype, np.integer):
        dtype, flat = "int64", [str(x) for x in arr.ravel().tolist()]
    else:
        dtype, flat = "float64", [repr(x) for x in arr.astype(np.float64).ravel().tolist()]
    shape = arr.shape
    cols = int(np.prod(shape[1:])) if len(shape) > 1 else 1
    rows = [" ".join(flat[i : i + cols]) for i in range(0, len(flat), cols)]
    attrs = {"dtype": dtype, "shape": " ".join(str(s) for s in shape)}
    return attrs, "\n".join(rows)


def decode_array(dtype: str, shape_text: str, text: str) -> np.ndarray:
    """The array written by ``encode_array``."""
    if dtype not in DTYPES:
        raise DecodeError(f"unknown array dtype {dtype!r}")
    try:
        shape = tuple(int(s) for s in shape_text.split())
    except ValueError:
        raise DecodeError(f"bad array shape {shape_text!r}") from None
    if any(s < 0 for s in shape):
        raise DecodeError(f"bad array shape {shape_text!r}")
    parts = (text or "").split()
    expected = int(np.prod(shape)) if shape else 1
    if len(parts) != expected:
        raise DecodeError(f"array of shape {shape} needs {expected} values, found {len(parts)}")
    try:
        if dtype == "bool":
            if any(p not in ("0", "1") for p in parts):
                raise ValueError
            arr = np.array([p == "1" for p in parts], dtype=bool)
        elif dtype == "int64":
            arr = np.array([int(p) for p in parts], dtype=np.int64)
        else:
            arr = np.array(parts, dtype=np.float64)
    except ValueError:
        raise DecodeError(f"array values are not all of type {dtype}") from None
    if dtype == "float64" and not np.isfinite(arr).all():
        raise DecodeError("NaN or infinite numbers are not allowed")
    return arr.reshape(shape)
