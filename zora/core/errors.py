"""The errors ZORA raises for things a user can get wrong."""

from __future__ import annotations

import contextlib
import os
import traceback
from pathlib import Path


class ZoraError(Exception):
    """Base class of ZORA's user-facing errors (reported in one line by the CLI)."""


class StaleHandleError(ZoraError, LookupError):
    """A handle to a component that was removed from its model was used."""


class _AtStep(ZoraError):
    """An error raised at one step of a run, by or about one component."""

    def __init__(self, message: str, step: int, component: str) -> None:
        super().__init__(message)
        self.step = step
        self.component = component

    def __reduce__(self) -> tuple:
        # picklable, so a run in another process (a pool, dask) reports it as itself
        return type(self), (str(self), self.step, self.component)


class SimulationDiverged(_AtStep, FloatingPointError):
    """A non-finite value appeared; the model keeps the last good state."""


class ModelDegenerate(_AtStep, RuntimeError):
    """An agent found that the model can no longer become what it should (a mesh that
    collapsed): the run stops instead of reporting the wreck as settled."""


class UnstableStep(ZoraError, ValueError):
    """The time step is longer than the model's stiffest relation allows: a run would
    shake itself apart (``physics/stability.py``), so it is refused before it starts."""


class UserCodeError(ZoraError):
    """Python code the user gave (a model file, a component) raised: the message names the
    file, line and exception; exit status 3."""


class SetupError(ZoraError, RuntimeError):
    """A package or service the request needs is missing or unreachable (an extra not
    installed, a cluster not running): bad input, exit status 2."""


def raised_at(exc: BaseException, path: str | os.PathLike[str] | None = None) -> str:
    """``file:line`` where ``exc`` was raised in the user's code: the innermost frame in
    the file ``path`` if given (or the line of a syntax error in it), else the innermost
    frame outside zora and installed packages, else the innermost frame."""
    frames = traceback.extract_tb(exc.__traceback__)
    if path is not None:
        target = Path(path).resolve()
        mine = [f for f in frames if Path(f.filename).resolve() == target]
        if mine:
            return f"{path}:{mine[-1].lineno}"
        if isinstance(exc, SyntaxError) and exc.lineno:
            return f"{path}:{exc.lineno}"
    package = Path(__file__).resolve().parent.parent
    outside = [f for f in frames if not Path(f.filename).resolve().is_relative_to(package)
               and "site-packages" not in f.filename and "<frozen" not in f.filename]
    if not (outside or frames):
        return str(path or "?")
    frame = (outside or frames)[-1]
    name = frame.filename
    with contextlib.suppress(ValueError):
        name = str(Path(name).resolve().relative_to(Path.cwd()))
    return f"{name}:{frame.lineno}"
