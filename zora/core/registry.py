"""The type registry: a stable type name for each component class, for files and the GUI.

Classes register by declaring ``type_name`` in their class statement::

    class Column(zora.Group, type_name="twister.Column"): ...

Files name types, never Python modules, so loading a file imports nothing it names.
The registry is process-wide, like Python's own class table; it holds classes, not state.
"""

from __future__ import annotations

from collections.abc import Callable

_TYPES: dict[str, type] = {}
_PROVIDERS: list[Callable[[], None]] = []  # register more types when a name is unknown


def add_provider(provider) -> None:
    """Call ``provider()`` (once) the first time an unknown type name is looked up.

    The package installs one that imports its own shipped applications, so a file saved
    by an application loads without the caller importing it first.
    """
    _PROVIDERS.append(provider)


def register(cls: type, type_name: str) -> None:
    """Record ``cls`` under ``type_name``; a redefinition of the same class replaces it."""
    existing = _TYPES.get(type_name)
    if existing is not None and existing is not cls:
        same = (existing.__module__, existing.__qualname__) == (cls.__module__, cls.__qualname__)
        if not same:
            raise TypeError(
                f"type name {type_name!r} is already used by "
                f"{existing.__module__}.{existing.__qualname__}"
            )
    _TYPES[type_name] = cls
    cls._type_name = type_name


def lookup(type_name: str) -> type:
    """The class registered under ``type_name``; ``KeyError`` with the known names if none."""
    while type_name not in _TYPES and _PROVIDERS:
        _PROVIDERS.pop(0)()
    try:
        return _TYPES[type_name]
    except KeyError:
        raise KeyError(f"unknown component type {type_name!r}") from None


def type_name_of(cls: type) -> str:
    """The registered name of ``cls`` (its own registration, not a base class's)."""
    name = cls.__dict__.get("_type_name")
    if name is None:
        raise TypeError(
            f"{cls.__qualname__} has no type name; declare it with "
            f"class {cls.__name__}(..., type_name='package.{cls.__name__}')"
        )
    return name


def registered() -> dict[str, type]:
    """A copy of the registry: type name -> class (after running the providers)."""
    while _PROVIDERS:
        _PROVIDERS.pop(0)()
    return dict(_TYPES)
