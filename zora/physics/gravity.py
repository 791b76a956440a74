"""Gravity: a uniform acceleration (m/s^2) on one body or every body of a group."""

from __future__ import annotations

from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.properties import Property
from zora.physics.fields import LinearField


class Gravity(LinearField, type_name="zora.Gravity"):
    """Weight ``mass * acceleration`` on every body of the target."""

    acceleration = Property("vec3", (0.0, 0.0, -9.81), unit="m/s^2",
                            doc="gravitational acceleration")

    def __init__(self, target: Component, acceleration: Any = (0.0, 0.0, -9.81),
                 name: str | None = None, **props: Any) -> None:
        super().__init__(target, name, acceleration=acceleration, **props)

    def contribute(self, accel: np.ndarray, drag: np.ndarray) -> None:
        np.add.at(accel, self._rows, self._values["acceleration"])
