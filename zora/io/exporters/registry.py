"""Exporters found by format name, so applications add formats without touching the CLI.

An exporter is ``write(model, path, **options)``. An application may also register a
more specific exporter for a format that exists already, with ``applies(model)`` saying
when it is the one to use (the Twister's columns table for ``csv``); the last registered
that applies wins, the generic one is the fallback. A format with no generic exporter
exists only for the models it applies to (``frames-dxf`` for a QuadMesher).

Options (``zora export --opt name=value``) are declared with the exporter: a name, a
type, a default, a range and a line of help, checked before anything is written.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from zora.io.exporters.option import Option
from zora.model import Model

Writer = Callable[..., "str | None"]  # may return a one-line summary of what it wrote


@dataclass(frozen=True)
class Exporter:
    name: str
    write: Writer
    description: str
    applies: Callable[[Model], bool] | None = None
    options: tuple[Option, ...] = field(default_factory=tuple)
    suffix: str = ""  # the file name ending a file of this format takes (".dxf")

    def parse_options(self, given: dict[str, str]) -> dict[str, Any]:
        """Check ``name -> text`` against the declared options; every default filled in."""
        known = {o.name: o for o in self.options}
        for name in given:
            if name not in known:
                allowed = ", ".join(known) or "none"
                raise ValueError(f"--opt {name}: format {self.name!r} has no option "
                                 f"{name!r} (options: {allowed})")
        return {o.name: (o.parse(given[o.name], self.name) if o.name in given else o.default)
                for o in self.options}


_EXPORTERS: dict[str, list[Exporter]] = {}
_LOADED: list[Callable[..., None]] = []  # the registration functions already called


def register_exporter(name: str, write: Writer, description: str,
                      applies: Callable[[Model], bool] | None = None,
                      options: tuple[Option, ...] = (), suffix: str = "") -> None:
    """Make ``zora export --to name`` call ``write(model, path, **options)``."""
    entries = _EXPORTERS.setdefault(name, [])
    entries[:] = [e for e in entries if (e.write.__module__, e.write.__qualname__)
                  != (write.__module__, write.__qualname__)]
    entries.append(Exporter(name, write, description, applies, tuple(options),
                            suffix or f".{name.split('-')[-1]}"))


def _all() -> dict[str, list[Exporter]]:
    from zora.core.registry import registered

    _load_builtin()
    registered()  # the shipped applications register their formats on import
    return _EXPORTERS


def formats() -> dict[str, str]:
    """Format name -> description of its generic exporter (or its first specific one)."""
    out = {}
    for name, entries in sorted(_all().items()):
        generic = [e.description for e in entries if e.applies is None]
        out[name] = generic[-1] if generic else entries[-1].description
    return out


def listing() -> dict[str, list[Exporter]]:
    """Format name -> its exporters, the generic one first, then each application's in
    the order they registered (for ``zora export --list``: each with its own options)."""
    return {name: sorted(entries, key=lambda e: e.applies is not None)
            for name, entries in sorted(_all().items())}


def formats_for(model: Model) -> dict[str, Exporter]:
    """The formats that apply to ``model``, each with the exporter that would write it."""
    out = {}
    for name, entries in sorted(_all().items()):
        entry = _pick(entries, model)
        if entry is not None:
            out[name] = entry
    return out


def _pick(entries: list[Exporter], model: Model) -> Exporter | None:
    """The most specific exporter that applies (newest first), else the generic one."""
    for entry in reversed(entries):
        if entry.applies is not None and entry.applies(model):
            return entry
    generic = [e for e in entries if e.applies is None]
    return generic[-1] if generic else None


def exporter_for(name: str, model: Model) -> Exporter:
    """The exporter to use for ``name`` on ``model``; ``KeyError`` if the format is unknown
    or does not apply to this model."""
    entries = _all().get(name)
    if not entries:
        raise KeyError(f"unknown export format {name!r}; formats: {', '.join(formats())}")
    entry = _pick(entries, model)
    if entry is None:
        fit = ", ".join(formats_for(model))
        raise KeyError(f"format {name!r} does not apply to model {model.name!r} "
                       f"(formats that do: {fit})")
    return entry


def export(model: Model, name: str, path: str | os.PathLike[str],
           options: dict[str, str] | None = None) -> str | None:
    """Write ``model`` to ``path`` in format ``name`` (atomically). ``options`` are text
    values, checked against the exporter's declared options before anything is written.
    Returns the exporter's one-line summary, if it gives one."""
    exporter = exporter_for(name, model)
    return exporter.write(model, path, **exporter.parse_options(options or {}))


def _load_builtin() -> None:
    from zora.io.exporters import builtin

    if builtin.register not in _LOADED:
        _LOADED.append(builtin.register)
        builtin.register(register_exporter)
