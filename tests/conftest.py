"""Shared helpers for the test suite."""

from __future__ import annotations

import numpy as np
import pytest

import zora


@pytest.fixture
def oscillator():
    """A factory: a fixed anchor and a mass on a spring along x, no gravity."""

    def make(integrator: str = "semi-implicit-euler", dt: float = 1e-3, mass: float = 2.0,
             stiffness: float = 50.0, damping: float = 0.0, stretch: float = 0.5):
        m = zora.Model(dt=dt, integrator=integrator)
        a = m.add(zora.Particle(position=(0, 0, 0), fixed=True))
        b = m.add(zora.Particle(position=(1.0 + stretch, 0, 0), mass=mass))
        m.add(zora.Spring(a, b, stiffness=stiffness, damping=damping, rest_length=1.0))
        return m, b

    return make


def crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Times where x crosses zero upwards, linearly interpolated."""
    idx = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    return t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
