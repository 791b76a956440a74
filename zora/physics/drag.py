"""Viscous drag: a force -coefficient * velocity (N) that slows fast bodies down."""

from __future__ import annotations

from typing import Any

import numpy as np

from zora.core.component import Component
from zora.core.properties import Property
from zora.physics.fields import LinearField


class ViscousDrag(LinearField, type_name="zora.ViscousDrag"):
    """Drag ``-coefficient * velocity`` on every body of the target."""

    coefficient = Property("float", 0.1, unit="N s/m", min=0.0, doc="force per unit speed")

    def __init__(self, target: Component, coefficient: float = 0.1, name: str | None = None,
                 **props: Any) -> None:
        super().__init__(target, name, coefficient=coefficient, **props)

    def contribute(self, accel: np.ndarray, drag: np.ndarray) -> None:
        np.add.at(drag, self._rows, self._values["coefficient"])
