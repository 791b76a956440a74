"""Typed, self-describing properties: the metadata that drives validation, files and the GUI.

A ``Property`` is a descriptor declared on a component class. It knows its kind (float,
int, bool, str, choice, vec3, quat, ref, array), default, unit, range, doc and whether it is
saved. An ``array`` property is bulk state (a group's positions, a mesh's faces): its
``dtype`` and ``shape`` (``None`` for a length that varies) are metadata too, so files, the
GUI and the command line handle it without code of the component's own.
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

KINDS = ("float", "int", "bool", "str", "choice", "vec3", "quat", "ref", "array")

#: the element types an ``array`` property may have
DTYPES = {"float64": np.float64, "int64": np.int64, "bool": np.bool_}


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
        dtype: for ``kind="array"``, one of ``DTYPES``.
        shape: for ``kind="array"``, the shape, ``None`` where a length varies
            (``(None, 3)``: any number of 3-vectors).
        saved_as: the name files give it, if not its own (an ``<array>`` element's name).
        absent: what a saved file without the property means (files written before it
            existed), if not ``default``: a property that changed the behaviour gives
            older files the behaviour they were made with.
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
        dtype: str = "float64",
        shape: tuple[int | None, ...] = (None,),
        saved_as: str | None = None,
        absent: Any = None,
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown property kind {kind!r}; expected one of {KINDS}")
        if kind == "choice" and not choices:
            raise ValueError("a choice property needs choices")
        if kind == "array" and dtype not in DTYPES:
            raise ValueError(f"unknown array dtype {dtype!r}; expected one of {tuple(DTYPES)}")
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
        self.dtype = dtype
        self.shape = tuple(shape)
        self.name = ""
        self._saved_as = saved_as
        self.absent = absent

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @property
    def file_name(self) -> str:
        """The name files give the property (its own unless ``saved_as`` says otherwise)."""
        return self._saved_as or self.name

    @property
    def shape_text(self) -> str:
        """An ``array`` property's shape and type as messages show it: ``N x 3 float64``."""
        return f"{_dims_text(self.shape)} {self.dtype}"

    @property
    def kind_text(self) -> str:
        """The kind as docs show it (an array with its shape and type: ``array N x 3 float64``)."""
        return f"array {self.shape_text}" if self.kind == "array" else self.kind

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

    def fit(self, value: np.ndarray, rows: int, owner: Any = "") -> np.ndarray:
        """An ``array`` value (validated) with ``rows`` rows: one row (or a scalar, for
        one value per row) is given to every row; any other count is a ``ValueError``."""
        if value.ndim < len(self.shape):
            return np.broadcast_to(value, (rows, *self.shape[1:])).copy()
        if len(value) == rows:
            return value
        label = owner if isinstance(owner, str) else owner.label
        raise ValueError(f"{label}.{self.name}: expected {rows} rows, got {len(value)}")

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
            **({"dtype": self.dtype, "shape": list(self.shape)} if self.kind == "array"
               else {}),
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


def _array(prop: Property, v: Any) -> np.ndarray:
    dtype = DTYPES[prop.dtype]
    try:
        raw = np.asarray(v)
        if dtype is np.bool_ and raw.dtype != np.bool_ and not (
                np.issubdtype(raw.dtype, np.integer) and np.isin(raw, (0, 1)).all()):
            raise _Invalid(f"expected true/false values, got {raw.dtype} values")
        if dtype is np.int64 and raw.size and not (np.issubdtype(raw.dtype, np.integer) or (
                np.issubdtype(raw.dtype, np.floating) and np.isfinite(raw).all()
                and (raw == np.round(raw)).all())):
            raise _Invalid("expected whole numbers")
        if dtype is np.float64 and (raw.dtype == np.bool_ or not (
                np.issubdtype(raw.dtype, np.number) or raw.size == 0)):
            raise _Invalid(f"expected numbers, got {raw.dtype} values")
        arr = np.array(raw, dtype=dtype)
    except (TypeError, ValueError):
        raise _Invalid("expected an array of numbers") from None
    shape = prop.shape
    fixed = shape[1:]
    if arr.ndim == len(shape):
        bad = any(want is not None and got != want for got, want in zip(arr.shape, shape,
                                                                        strict=True))
    else:  # one row, or one value, for every row (``fit`` gives it to each)
        bad = arr.ndim != 0 and arr.shape != fixed
    if bad:
        raise _Invalid(f"expected shape ({_dims_text(shape)}), got {arr.shape}")
    if dtype is np.float64 and not np.isfinite(arr).all():
        raise _Invalid("expected finite numbers (no NaN or infinity)")
    if dtype is not np.bool_ and arr.size:
        if prop.min is not None and arr.min() < prop.min:
            _out_of_range(prop, arr, int(np.argmin(arr)), "below the minimum", prop.min)
        if prop.max is not None and arr.max() > prop.max:
            _out_of_range(prop, arr, int(np.argmax(arr)), "above the maximum", prop.max)
    return arr


def _dims_text(shape: tuple) -> str:
    """An array shape as messages show it, ``N`` where its length varies: ``N x 3``."""
    return " x ".join("N" if n is None else str(n) for n in shape)


def _out_of_range(prop: Property, arr: np.ndarray, flat: int, word: str, bound: float) -> None:
    at = [int(i) for i in np.unravel_index(flat, arr.shape)]
    raise _Invalid(f"value {_fmt(arr.flat[flat].item())} at {at} is {word} "
                   f"{_fmt(bound)}{prop._u()}")


_VALIDATORS = {
    "float": _float,
    "int": _int,
    "bool": _bool,
    "str": _str,
    "choice": _choice,
    "vec3": _vec3,
    "quat": _quat,
    "ref": _ref,
    "array": _array,
}


def properties_of(cls: type) -> dict[str, Property]:
    """All properties of a component class, base classes first, in declaration order."""
    out: dict[str, Property] = {}
    for klass in reversed(cls.__mro__):
        for name, value in vars(klass).items():
            if isinstance(value, Property):
                out[name] = value
    return out
