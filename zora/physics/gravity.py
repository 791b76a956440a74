"""Gravity: a uniform acceleration (m/s^2) on one body or every body of a group."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from zora.core.component import Component
from zora.core.properties import Property
from zora.physics.relations import GlobalRelation
from zora.physics.world import State, World


@njit(cache=True)
def add_gravity(force, mass, rows, g):  # pragma: no cover
    for k in range(rows.shape[0]):
        i = rows[k]
        m = mass[i]
        force[i, 0] += m * g[0]
        force[i, 1] += m * g[1]
        force[i, 2] += m * g[2]


class Gravity(GlobalRelation, type_name="zora.Gravity"):
    """Weight ``mass * acceleration`` on every body of the target."""

    acceleration = Property("vec3", (0.0, 0.0, -9.81), unit="m/s^2",
                            doc="gravitational acceleration")

    def __init__(self, target: Component, acceleration: Any = (0.0, 0.0, -9.81),
                 name: str | None = None, **props: Any) -> None:
        super().__init__(target, name, acceleration=acceleration, **props)

    def add_forces(self, world: World, state: State) -> None:
        add_gravity(state.force, state.mass, self._rows, np.asarray(self._values["acceleration"]))
