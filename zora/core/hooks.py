"""The hooks a component may offer, declared once.

The engine, the files, the sweeps and the GUI find what a component can do by these
protocols (``isinstance(component, Agent)``), never by probing names. A class offers a
hook by defining the method; it need not inherit from the protocol.

The GUI's hook is a class attribute, ``renderer = "module:Class"``: a string, so that
headless runs import nothing of the GUI; ``zora/view/renderers.py`` resolves it.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Agent(Protocol):
    """Runs its rules once per model step, after the physics (``dt`` in seconds)."""

    def update(self, dt: float) -> None: ...


@runtime_checkable
class Settling(Protocol):
    """Says whether it has come to rest (growth done, no more splits), for
    ``Model.run(until_stable=True)``."""

    def settled(self) -> bool: ...


@runtime_checkable
class Advising(Protocol):
    """Gives advice on the model as set up, one line each (``zora run`` prints them)."""

    def notes(self) -> list[str]: ...


@runtime_checkable
class Phased(Protocol):
    """Says which phase of its process it is in ("growing", "aligning", "settled"...), for
    the GUI's status line and ``zora run``'s progress."""

    def phase(self) -> str: ...


@runtime_checkable
class Measured(Protocol):
    """Reports figures of its state (``Model.metrics``, sweeps' results, the GUI's plots)."""

    def metrics(self) -> dict[str, Any]: ...


class Target(NamedTuple):
    """A figure a model aims for: metric ``metric`` at most (``bound="max"``) or at least
    (``"min"``) ``value``, in the metric's own unit."""

    metric: str
    bound: str
    value: float

    def met(self, metrics: dict[str, Any]) -> bool | None:
        """Whether ``metrics`` meet the target (None if they do not report the metric)."""
        x = metrics.get(self.metric)
        if not isinstance(x, int | float) or isinstance(x, bool):
            return None
        return x <= self.value if self.bound == "max" else x >= self.value

    def __str__(self) -> str:
        return f"{self.metric} {'<=' if self.bound == 'max' else '>='} {self.value:g}"


@runtime_checkable
class Targeted(Protocol):
    """States the figures it aims for (the GUI draws them into the plots; ``zora info``
    and the quality benchmark say which are met)."""

    def targets(self) -> list[Target]: ...


@runtime_checkable
class Constraining(Protocol):
    """Holds bodies within a hard limit: after each committed substep, moves the bodies
    that crossed it back onto it, in place (positions only: the world then sets the
    velocities of the bodies moved). Returns whether it moved any."""

    def project(self, world: Any) -> bool: ...


@runtime_checkable
class MeshSource(Protocol):
    """Is a surface: node positions (V, 3) in metres and faces (F, k) as indices into
    them, drawn as a mesh by the GUI and by every generic exporter."""

    def mesh_geometry(self) -> tuple[np.ndarray, np.ndarray]: ...


@runtime_checkable
class Previewable(Protocol):
    """Draws itself into a matplotlib ``axes`` for a sweep's preview picture."""

    def preview(self, axes: Any) -> None: ...


@runtime_checkable
class Bulk(Protocol):
    """A group whose members are rows of arrays (``group[i]`` makes a handle): files
    refer to a member as ``uid[index]``."""

    def __len__(self) -> int: ...

    def member_index(self, handle: Any) -> int: ...

