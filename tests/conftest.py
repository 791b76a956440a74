"""Shared helpers for the test suite."""

from __future__ import annotations

import fcntl
import json

import numpy as np
import pytest

import zora


def _long_first(item: pytest.Item) -> int:
    """Rank for the run order: the longest units (the fine mesh, the browser tests, the
    exported frames) start first, so with two workers none is left for last (the suite
    then takes about half the sum, not a long unit after everything else). The browser
    tests come one after another on each worker, so its browser is launched once."""
    if item.module.__name__.endswith("quadmesher_fine"):
        return 0
    if item.module.__name__.endswith("view_browser"):
        return 1
    return 2 if item.get_closest_marker("xdist_group") is not None else 3


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    items.sort(key=_long_first)  # stable: the files' order within each rank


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
def settled(tmp_path_factory, request):
    """``settled(key, build, **run)`` -> (state file, {"stable", "steps"}): the model
    ``build()`` returns, run with ``run`` once per test session and saved; with xdist the
    workers share it (the first to ask computes it, the others wait for it), so slow
    settling runs are paid once however the test files are spread."""
    root = tmp_path_factory.getbasetemp()
    if hasattr(request.config, "workerinput"):  # an xdist worker: the run's common folder
        root = root.parent

    def get(key: str, build, **run):
        path = root / f"settled-{key}.xml"
        meta = root / f"settled-{key}.json"
        with open(root / f"settled-{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
            if not meta.exists():
                model = build()
                result = model.run(**run)
                zora.save(model, path)
                meta.write_text(json.dumps({"stable": result.stable, "steps": result.steps}))
        return path, json.loads(meta.read_text())

    return get


def settled_pavilion(settled):
    """The built-in pavilion run until stable (the shared state file and its run)."""
    from zora.apps.quadmesher import quadmesher

    return settled("pavilion", quadmesher, until_stable=True, max_steps=8000)


def settled_small_twister(settled, folder):
    """The small Twister habitat run until stable (the shared state file and its run)."""
    from zora.apps.twister import twister

    habitat = small_habitat(folder)
    return settled("small-twister", lambda: twister(habitat=str(habitat), seed=2),
                   until_stable=True, max_steps=20_000)


def small_habitat(folder):
    """The small Twister habitat (``SMALL_HABITAT``) as a file in ``folder``."""
    habitat = folder / "small.json"
    habitat.write_text(json.dumps(SMALL_HABITAT))
    return habitat


@pytest.fixture(scope="session")
def pavilion_state(settled):
    """The built-in pavilion run until stable, saved once per test run."""
    return settled_pavilion(settled)[0]


@pytest.fixture(scope="session")
def twister_state(settled, tmp_path_factory):
    """A small Twister habitat run until stable, saved once per test run."""
    return settled_small_twister(settled, tmp_path_factory.mktemp("twister"))[0]
