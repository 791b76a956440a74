"""Axis springs: pull one body to lie along a fixed axis from another, within a tilt.

For bodies a and b with d = x_b - x_a, the part of d across the axis, h, is pulled back:
``F_b = -stiffness * h`` and ``F_a = +stiffness * h``. Where the tilt (the angle between
d and the axis) exceeds ``max_angle_deg``, ``limit_stiffness`` adds a much stiffer pull
on the excess. The Groningen Twister's columns (top over foot) are such springs.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from numba import njit

from zora.core.component import Component
from zora.core.properties import Property
from zora.physics.numerics import dot, norm
from zora.physics.relations import LocalRelation
from zora.physics.stability import Stiffness
from zora.physics.table import Table
from zora.physics.world import State, World


@njit(cache=True)
def axis_forces(pos, force, a_rows, b_rows, axis, k, k_limit, tan_max):  # pragma: no cover
    for s in range(a_rows.shape[0]):
        i, j = a_rows[s], b_rows[s]
        n = axis[s]
        d = pos[j] - pos[i]
        along = d[0] * n[0] + d[1] * n[1] + d[2] * n[2]
        h = d - along * n
        length = np.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2)
        f = -k[s] * h
        allowed = abs(along) * tan_max[s]
        if length > allowed and length > 1e-300:
            f -= k_limit[s] * (length - allowed) * (h / length)
        force[j] += f
        force[i] -= f


class AxisSpring(LocalRelation, type_name="zora.AxisSpring"):
    """Keeps body b along ``axis`` from body a (both particles), tilting at most so far."""

    columns: ClassVar[dict[str, Any]] = {
        **LocalRelation.columns,
        "axis": (np.float64, (3,), 0.0),
        "stiffness": (np.float64, (), 1.0),
        "limit_stiffness": (np.float64, (), 100.0),
        "tan_max": (np.float64, (), 0.0),
    }

    axis = Property("vec3", (0.0, 0.0, 1.0), field="axis", doc="the direction to align with")
    stiffness = Property("float", 1.0, unit="N/m", min=0.0, field="stiffness",
                         doc="pull per metre of offset across the axis")
    limit_stiffness = Property("float", 100.0, unit="N/m", min=0.0, field="limit_stiffness",
                               doc="pull per metre of offset beyond the maximum tilt")
    max_angle_deg = Property("float", 10.0, unit="deg", min=0.0, max=89.0,
                             doc="the largest tilt from the axis")

    def __init__(self, a: Component, b: Component, stiffness: float = 1.0,
                 max_angle_deg: float = 10.0, name: str | None = None, **props: Any) -> None:
        super().__init__(a, b, name, stiffness=stiffness, max_angle_deg=max_angle_deg,
                         **props)

    def _prop_set(self, prop: Property, value: Any) -> None:
        if prop.name == "axis":
            value = np.asarray(value, dtype=np.float64)
            value = value / max(float(norm(value)), 1e-300)
        super()._prop_set(prop, value)
        if prop.name == "max_angle_deg" and self._table is not None and self._row_ids.size:
            self._table.write("tan_max", self._table.rows(self._row_ids),
                              math.tan(math.radians(value)))

    def _create_rows(self) -> None:
        super()._create_rows()
        rows = self._table.rows(self._row_ids)
        self._table.write("tan_max", rows, math.tan(math.radians(self._values["max_angle_deg"])))

    def tilt_deg(self) -> float:
        """The current angle (degrees) between a -> b and the axis, for the first pair."""
        t = self._table
        row = t.row(int(self._row_ids[0]))
        b = self._world.bodies
        d = b.col("pos")[b.row(int(t.col("b")[row]))] - b.col("pos")[b.row(int(t.col("a")[row]))]
        n = t.col("axis")[row]
        along = float(dot(d, n))
        return math.degrees(math.atan2(float(norm(d - along * n)), abs(along)))

    @classmethod
    def table_stiffness(cls, world: World, table: Table,
                        plan: tuple[np.ndarray, np.ndarray]) -> Stiffness:
        """Stiffness plus limit stiffness: beyond the tilt both pull."""
        return Stiffness(*plan, table.col("stiffness") + table.col("limit_stiffness"),
                         table.col("owner"))

    @classmethod
    def batch_forces(cls, world: World, table: Table, plan: tuple[np.ndarray, np.ndarray],
                     state: State, fused: bool = False) -> None:
        a_rows, b_rows = plan
        axis_forces(state.pos, state.force, a_rows, b_rows, table.col("axis"),
                    table.col("stiffness"), table.col("limit_stiffness"), table.col("tan_max"))
