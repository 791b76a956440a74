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


SMALL_HABITAT = {
    "slab": {"outline": [[0, 0], [30, 0], [30, 22], [12, 22], [12, 14], [0, 14]],
             "height": 4.0},
    "openings": [[[20, 6], [24, 6], [24, 10], [20, 10]]],
    "joints": [[[16, 0], [16, 22]]],
    "paths": [{"centreline": [[-2, 4], [32, 7]], "width": 2.5}],
}


@pytest.fixture(scope="session")
def pavilion_state(tmp_path_factory):
    """The built-in pavilion run until stable, saved once per test session."""
    from zora.apps.quadmesher import quadmesher

    m = quadmesher()
    m.run(until_stable=True, max_steps=8000)
    path = tmp_path_factory.mktemp("pavilion") / "pavilion.xml"
    zora.save(m, path)
    return path


@pytest.fixture(scope="session")
def twister_state(tmp_path_factory):
    """A small Twister habitat run until stable, saved once per test session."""
    import json

    from zora.apps.twister import twister

    folder = tmp_path_factory.mktemp("twister")
    habitat = folder / "small.json"
    habitat.write_text(json.dumps(SMALL_HABITAT))
    m = twister(habitat=str(habitat), seed=1)
    m.run(until_stable=True, max_steps=6000)
    path = folder / "columns.xml"
    zora.save(m, path)
    return path
