"""Magnets: a force of magnitude |strength| / max(d, min_distance)^2 between two bodies.

Positive strength attracts, negative repels. The minimum distance keeps the force finite
when the bodies meet.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numba import njit

from zora.core.component import Component
from zora.core.properties import Property
from zora.physics.pairs import anchored_pair
from zora.physics.relations import LocalRelation
from zora.physics.stability import Stiffness
from zora.physics.table import Table
from zora.physics.world import ROTATES, State, World


@njit(cache=True)
def magnet_scatter(pos, vel, q, omega, force, torque, rotates, a_rows, b_rows, anchor_a,
                   anchor_b, strength, min_distance):  # pragma: no cover
    """Add the forces (and torques, for anchored rigid bodies) of every magnet row."""
    for s in range(a_rows.shape[0]):
        i, j = a_rows[s], b_rows[s]
        d, ra, rb, _ = anchored_pair(pos, vel, q, omega, rotates, i, j, anchor_a[s],
                                     anchor_b[s])
        dist = np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        if dist <= 1e-300:
            continue
        clamped = max(dist, min_distance[s])
        f = (strength[s] / (clamped * clamped)) * (d / dist)  # towards b when attracting
        force[i] += f
        force[j] -= f
        if rotates[i]:
            torque[i] += np.cross(ra, f)
        if rotates[j]:
            torque[j] -= np.cross(rb, f)


class Magnet(LocalRelation, type_name="zora.Magnet"):
    """An inverse-square attraction (strength > 0) or repulsion (< 0) between two bodies."""

    columns: ClassVar[dict[str, Any]] = {
        **LocalRelation.columns,
        "strength": (np.float64, (), 1.0),
        "min_distance": (np.float64, (), 1e-3),
    }

    strength = Property("float", 1.0, unit="N m^2", field="strength",
                        doc="force times distance squared; positive attracts, negative repels")
    min_distance = Property("float", 1e-3, unit="m", min=1e-9, field="min_distance",
                            doc="below this distance the force stops growing")

    def __init__(self, a: Component, b: Component, strength: float = 1.0,
                 min_distance: float = 1e-3, name: str | None = None, **props: Any) -> None:
        super().__init__(a, b, name, strength=strength, min_distance=min_distance, **props)

    @classmethod
    def table_stiffness(cls, world: World, table: Table,
                        plan: tuple[np.ndarray, np.ndarray]) -> Stiffness:
        """A repelling magnet's stiffness 2 |strength| / d^3 at the distance now (an
        attracting one pushes back less the closer the bodies come: no stiffness)."""
        a_rows, b_rows = plan
        pos = world.bodies.col("pos")
        d = np.maximum(np.linalg.norm(pos[b_rows] - pos[a_rows], axis=1),
                       table.col("min_distance"))
        k = 2.0 * np.maximum(-table.col("strength"), 0.0) / d ** 3
        return Stiffness(a_rows, b_rows, k, table.col("owner"))

    @classmethod
    def batch_forces(cls, world: World, table: Table, plan: tuple[np.ndarray, np.ndarray],
                     state: State, fused: bool = False) -> None:
        a_rows, b_rows = plan
        magnet_scatter(state.pos, state.vel, state.q, state.omega, state.force, state.torque,
                       (state.flags & ROTATES) != 0, a_rows, b_rows, table.col("anchor_a"),
                       table.col("anchor_b"), table.col("strength"), table.col("min_distance"))
