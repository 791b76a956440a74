"""The pull that draws every column's top towards the centre of its cell (Lloyd's step)."""

from __future__ import annotations

from typing import Any

import zora
from zora.apps.twister.swarm import ColumnSwarm
from zora.physics.relations import GlobalRelation
from zora.physics.stability import Stiffness
from zora.physics.world import State, World


class CellPull(GlobalRelation, type_name="twister.CellPull"):
    """Draws every free top of a column swarm towards the centre of its cell (N).

    The goal is the one the swarm names (``ColumnSwarm.pull_goals``: the centre of the
    top's cell, or its bare slab); the force is mass times the swarm's ``cell_pull``
    (1/s^2) times the offset (m). A force, not a change of velocity between steps, so a
    top that the pull and the pushes hold in balance is at rest."""

    swarm = zora.Property("ref", None, ref_type=ColumnSwarm,
                          doc="the column swarm whose tops it pulls")
    target = zora.Property("ref", None, ref_type=zora.Group, readonly=True,
                           doc="the swarm's tops, the bodies it acts on (set by the swarm)")

    def __init__(self, swarm: ColumnSwarm, name: str | None = None, **props: Any) -> None:
        super().__init__(swarm.find("tops"), name or "cell-pull", swarm=swarm, **props)

    def stiffness_pairs(self, world: World) -> list[Stiffness]:
        """Mass times ``cell_pull`` (N/m) on every top, towards its goal."""
        swarm = self._values["swarm"]
        gain = 0.0 if swarm is None or swarm.removed else swarm.cell_pull
        return [Stiffness.grounded(self._rows, gain * world.bodies.col("mass")[self._rows],
                                   self._uid)]

    def add_forces(self, world: World, state: State) -> None:
        swarm = self._values["swarm"]
        if swarm is None or swarm.removed:
            return
        rows, goals, gain = swarm.pull_goals()
        if rows.size:
            offset = goals - state.pos[rows, :2]
            state.force[rows, :2] += gain * state.mass[rows][:, None] * offset
