"""Exporters found by format name, so applications add formats without touching the CLI.

An exporter is ``write(model, path)``. An application may also register a more specific
exporter for a format that exists already, with ``applies(model)`` saying when it is the
one to use (the Twister's columns table for ``csv``); the last registered that applies
wins, the generic one is the fallback.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

from zora.model import Model

Writer = Callable[[Model, "str | os.PathLike[str]"], None]


@dataclass(frozen=True)
class Exporter:
    name: str
    write: Writer
    description: str
    applies: Callable[[Model], bool] | None = None


_EXPORTERS: dict[str, list[Exporter]] = {}


def register_exporter(name: str, write: Writer, description: str,
                      applies: Callable[[Model], bool] | None = None) -> None:
    """Make ``zora export --to name`` call ``write(model, path)``."""
    entries = _EXPORTERS.setdefault(name, [])
    entries[:] = [e for e in entries if (e.write.__module__, e.write.__qualname__)
                  != (write.__module__, write.__qualname__)]
    entries.append(Exporter(name, write, description, applies))


def formats() -> dict[str, str]:
    """Format name -> description of its generic exporter."""
    from zora.core.registry import registered

    _load_builtin()
    registered()  # the shipped applications register their formats on import
    out = {}
    for name, entries in sorted(_EXPORTERS.items()):
        generic = [e.description for e in entries if e.applies is None]
        out[name] = generic[-1] if generic else entries[-1].description
    return out


def exporter_for(name: str, model: Model) -> Exporter:
    """The exporter to use for ``name`` on ``model``; ``KeyError`` if the format is unknown."""
    _load_builtin()
    entries = _EXPORTERS.get(name)
    if not entries:
        from zora.core.registry import registered

        registered()  # the shipped applications register their formats on import
        entries = _EXPORTERS.get(name)
    if not entries:
        raise KeyError(f"unknown export format {name!r}; formats: {', '.join(formats())}")
    for entry in reversed(entries):  # the most specific that applies, newest first
        if entry.applies is not None and entry.applies(model):
            return entry
    generic = [e for e in entries if e.applies is None]
    if not generic:
        raise KeyError(f"format {name!r} does not apply to model {model.name!r}")
    return generic[-1]


def export(model: Model, name: str, path: str | os.PathLike[str]) -> None:
    """Write ``model`` to ``path`` in format ``name`` (atomically)."""
    exporter_for(name, model).write(model, path)


def _load_builtin() -> None:
    from zora.io.exporters import builtin  # noqa: F401  (registers on import)
