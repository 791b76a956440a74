"""The errors ZORA raises for things a user can get wrong."""

from __future__ import annotations


class ZoraError(Exception):
    """Base class of ZORA's user-facing errors (reported in one line by the CLI)."""


class StaleHandleError(ZoraError, LookupError):
    """A handle to a component that was removed from its model was used."""


class SimulationDiverged(ZoraError, FloatingPointError):
    """A non-finite value appeared; the model keeps the last good state."""

    def __init__(self, message: str, step: int, component: str) -> None:
        super().__init__(message)
        self.step = step
        self.component = component


class ModelDegenerate(ZoraError, RuntimeError):
    """An agent found that the model can no longer become what it should (a mesh that
    collapsed): the run stops instead of reporting the wreck as settled."""

    def __init__(self, message: str, step: int, component: str) -> None:
        super().__init__(message)
        self.step = step
        self.component = component


class UserCodeError(ZoraError):
    """Python code the user gave (a model file, a component) raised: the message names the
    file, line and exception; exit status 3."""


class SetupError(ZoraError, RuntimeError):
    """A package or service the request needs is missing or unreachable (an extra not
    installed, a cluster not running): bad input, exit status 2."""
