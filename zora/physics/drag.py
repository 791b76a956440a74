"""Viscous drag: a force -coefficient * velocity (N) that slows fast bodies down."""

from __future__ import annotations

from typing import Any

from numba import njit

from zora.core.component import Component
from zora.core.properties import Property
from zora.physics.relations import GlobalRelation
from zora.physics.world import State, World


@njit(cache=True)
def add_drag(force, vel, rows, c):  # pragma: no cover
    for k in range(rows.shape[0]):
        i = rows[k]
        force[i, 0] -= c * vel[i, 0]
        force[i, 1] -= c * vel[i, 1]
        force[i, 2] -= c * vel[i, 2]


class ViscousDrag(GlobalRelation, type_name="zora.ViscousDrag"):
    """Drag ``-coefficient * velocity`` on every body of the target."""

    coefficient = Property("float", 0.1, unit="N s/m", min=0.0, doc="force per unit speed")

    def __init__(self, target: Component, coefficient: float = 0.1, name: str | None = None,
                 **props: Any) -> None:
        super().__init__(target, name, coefficient=coefficient, **props)

    def add_forces(self, world: World, state: State) -> None:
        add_drag(state.force, state.vel, self._rows, self._values["coefficient"])
