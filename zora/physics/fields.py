"""Linear force fields: global relations whose force on a body is ``m * a - c * v``.

Gravity and viscous drag are of this kind. Each contributes to two per-body arrays,
an acceleration (m/s^2) and a drag coefficient (N s/m), compiled once per change; the
integrators apply them, the default integrator fused with the springs in one pass.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from zora.core.properties import Property
from zora.physics.relations import GlobalRelation
from zora.physics.world import State, World


class LinearField(GlobalRelation):
    """Base of global relations applied through the per-body field arrays."""

    linear_field = True

    def contribute(self, accel: np.ndarray, drag: np.ndarray) -> None:
        """Add this relation's acceleration and drag to the rows it acts on."""
        raise NotImplementedError

    def add_forces(self, world: World, state: State) -> None:
        """Fields are applied by the integrator from the compiled arrays, not per instance."""

    def _prop_set(self, prop: Property, value: Any) -> None:
        super()._prop_set(prop, value)
        world = getattr(self, "_world", None)
        if world is not None:
            world.fields_changed()
