"""Typed, self-describing properties: the metadata that drives validation, files and the GUI.

A ``Property`` is a descriptor declared on a component class. It knows its kind (float,
int, bool, str, choice, vec3, quat, ref), default, unit, range, doc and whether it is saved.
Setting it validates the value (``ValueError`` naming the component, property and reason),
stores it, and notifies observers. Where the value is stored is the component's business
(``Component._prop_get`` / ``_prop_set``): plain components keep it in the instance,
physics handles keep it in the world's arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from zora.core.component import Component

KINDS = ("float", "int", "bool", "str", "choice", "vec3", "quat", "ref")


class Property:
    """A typed attribute of a component class.

    Args:
        kind: one of ``KINDS``.
        default: the value a new component starts with (validated on first use).
        unit: SI unit shown with the value, e.g. ``"m"``, ``"kg"``, ``"N/m"``.
        min, max: inclusive range for numbers (per component for vectors).
        doc: one line for the property editor and the docs.
        saved: whether files hold it.
        choices: the allowed values for ``kind="choice"``.
        readonly: users may read but not set it (the engine still may).
        ref_type: for ``kind="ref"``, the component class the reference must be (any
            component if not given).
        field: name of the world column a physics handle stores it in.
    """

    def __init__(
        self,
        kind: str,
        default: Any = None,
        *,
        unit: str = "",
        min: float | None = None,
        max: float | None = None,
        doc: str = "",
        saved: bool = True,
        choices: Sequence[str] | None = None,
        readonly: bool = False,
        ref_type: type | None = None,
        field: str | None = None,
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown property kind {kind!r}; expected one of {KINDS}")
        if kind == "choice" and not choices:
            raise ValueError("a choice property needs choices")
        self.kind = kind
        self.default = default
        self.unit = unit
        self.min = min
        self.max = max
        self.doc = doc
        self.saved = saved
        self.choices = tuple(choices) if choices else ()
        self.readonly = readonly
        self.ref_type = ref_type
        self.field = field
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        return f"Property({self.name}: {self.kind}{unit})"

    def __get__(self, obj: Component | None, owner: type) -> Any:
        if obj is None:
            return self
        return obj._prop_get(self)

    def __set__(self, obj: Component, value: Any) -> None:
        if self.readonly:
            raise AttributeError(f"{obj.label}: property {self.name!r} is read-only")
        obj.set_property(self.name, value)

    # -- validation ---------------------------------------------------------------------------

    def validate(self, value: Any, owner: Any = "") -> Any:
        """Return ``value`` converted to this property's kind, or raise ``ValueError``.

        ``owner`` (a component or a name) is only used to word the error message.
        """
        try:
            return _VALIDATORS[self.kind](self, value)
        except _Invalid as exc:
            label = owner if isinstance(owner, str) else owner.label
            where = f"{label}.{self.name}" if label else self.name
            raise ValueError(f"{where}: {exc}") from None

    def check_range(self, x: float) -> None:
        if self.min is not None and x < self.min:
            raise _Invalid(f"{_fmt(x)} is below the minimum {_fmt(self.min)}{self._u()}")
        if self.max is not None and x > self.max:
            raise _Invalid(f"{_fmt(x)} is above the maximum {_fmt(self.max)}{self._u()}")

    def _u(self) -> str:
        return f" {self.unit}" if self.unit else ""

    def describe(self) -> dict[str, Any]:
        """The metadata as a plain dict (for the GUI, docs and ``zora info``)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "unit": self.unit,
            "min": self.min,
            "max": self.max,
            "doc": self.doc,
            "saved": self.saved,
            "choices": list(self.choices),
            "readonly": self.readonly,
        }


class _Invalid(Exception):
    pass


def _fmt(x: float) -> str:
    return repr(float(x)) if isinstance(x, float) else str(x)


def _is_bool(v: Any) -> bool:
    return isinstance(v, bool | np.bool_)


def _float(prop: Property, v: Any) -> float:
    if _is_bool(v) or not isinstance(v, int | float | np.integer | np.floating):
        raise _Invalid(f"expected a number, got {type(v).__name__} {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise _Invalid(f"expected a finite number, got {x}")
    prop.check_range(x)
    return x


def _int(prop: Property, v: Any) -> int:
    if _is_bool(v) or not isinstance(v, int | np.integer):
        if isinstance(v, float | np.floating) and float(v).is_integer():
            v = int(v)
        else:
            raise _Invalid(f"expected an integer, got {type(v).__name__} {v!r}")
    x = int(v)
    prop.check_range(x)
    return x


def _bool(prop: Property, v: Any) -> bool:
    if not _is_bool(v):
        raise _Invalid(f"expected true or false, got {type(v).__name__} {v!r}")
    return bool(v)


def _str(prop: Property, v: Any) -> str:
    if not isinstance(v, str):
        raise _Invalid(f"expected text, got {type(v).__name__} {v!r}")
    return v


def _choice(prop: Property, v: Any) -> str:
    if v not in prop.choices:
        raise _Invalid(f"{v!r} is not one of {', '.join(map(repr, prop.choices))}")
    return str(v)


def _vector(prop: Property, v: Any, n: int) -> np.ndarray:
    if isinstance(v, int | float | np.integer | np.floating) and not _is_bool(v):
        arr = np.full(n, float(v))
    else:
        try:
            arr = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            raise _Invalid(f"expected {n} numbers, got {v!r}") from None
        if arr.shape != (n,):
            raise _Invalid(f"expected {n} numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise _Invalid(f"expected finite numbers, got {arr.tolist()}")
    for x in arr:
        prop.check_range(float(x))
    return arr.copy()


def _vec3(prop: Property, v: Any) -> np.ndarray:
    return _vector(prop, v, 3)


def _quat(prop: Property, v: Any) -> np.ndarray:
    q = _vector(prop, v, 4)
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:
        raise _Invalid("a rotation quaternion cannot be zero")
    return q / norm


def _ref(prop: Property, v: Any) -> Any:
    if v is None:
        return None
    if not isinstance(v, prop.ref_type):
        raise _Invalid(f"expected a {prop.ref_type.__name__}, got a {type(v).__name__}")
    return v


_VALIDATORS = {
    "float": _float,
    "int": _int,
    "bool": _bool,
    "str": _str,
    "choice": _choice,
    "vec3": _vec3,
    "quat": _quat,
    "ref": _ref,
}


def properties_of(cls: type) -> dict[str, Property]:
    """All properties of a component class, base classes first, in declaration order."""
    out: dict[str, Property] = {}
    for klass in reversed(cls.__mro__):
        for name, value in vars(klass).items():
            if isinstance(value, Property):
                out[name] = value
    return out
