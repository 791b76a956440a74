"""The Twister's sensing kernels against scipy's k-d tree and a plain numpy reference."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from zora.apps.twister.cells import cell_sums
from zora.apps.twister.nearest import k_nearest


@pytest.mark.parametrize("seed", range(40))
def test_k_nearest_is_the_k_d_trees_answer(seed):
    rng = np.random.default_rng(seed)
    m, n, k = int(rng.integers(1, 80)), int(rng.integers(1, 400)), int(rng.integers(1, 10))
    # clustered, stretched centres, and points well outside their bounding box
    centres = rng.normal(0.0, 1.0, (m, 2)) * rng.uniform(0.01, 5.0, 2)
    points = rng.uniform(-12.0, 12.0, (n, 2))
    want_d, want_i = cKDTree(centres).query(points, k=k)
    dist, idx = k_nearest(points, centres, k)
    assert np.array_equal(idx, want_i.reshape(n, k))
    assert np.allclose(dist, want_d.reshape(n, k), rtol=1e-15, atol=0.0)


def test_k_nearest_breaks_ties_by_index_and_pads_missing():
    centres = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    dist, idx = k_nearest(np.zeros((1, 2)), centres, 6)
    assert idx.tolist() == [[0, 1, 2, 3, 4, 4]]
    assert dist[0, :4].tolist() == [1.0] * 4 and np.isinf(dist[0, 4:]).all()


def test_k_nearest_of_one_repeated_centre():
    dist, idx = k_nearest(np.array([[0.0, 0.0], [3.0, 4.0]]), np.array([[0.0, 0.0]] * 3), 2)
    assert idx.tolist() == [[0, 1], [0, 1]]
    assert dist.tolist() == [[0.0, 0.0], [5.0, 5.0]]


def _reference(samples, tops, radius, reach, slack):
    """The cells as the swarm computed them with a k-d tree and numpy."""
    m = len(tops)
    dist, idx = cKDTree(tops).query(samples, k=min(8, m))
    dist, idx = dist.reshape(len(samples), -1), idx.reshape(len(samples), -1)
    inside = dist <= radius[idx]
    by_others = inside[:, 1:].any(axis=1)
    bare = ~inside[:, 0] & ~by_others
    sole = inside[:, 0] & ~by_others
    owner = idx[:, 0]
    alone = inside.sum(axis=1) == 1
    carrier = idx[alone, np.argmax(inside[alone], axis=1)]
    needed = np.zeros(m)
    np.maximum.at(needed, carrier, np.hypot(*(samples[alone] - tops[carrier]).T))
    reach = reach + np.clip(reach - needed, 0.0, slack * reach)
    orphan = ~(dist[:, 1:] <= reach[idx[:, 1:]]).any(axis=1)
    size = np.bincount(owner, minlength=m)
    return {"size": size, "bare": np.bincount(owner[bare], minlength=m),
            "sole": np.bincount(owner[sole], minlength=m),
            "loss": np.bincount(owner[orphan], minlength=m), "bare_total": int(bare.sum()),
            "cx": np.bincount(owner, weights=samples[:, 0], minlength=m) / size,
            "hx": np.bincount(owner[bare], weights=samples[bare, 0], minlength=m)}


@pytest.mark.parametrize("seed", range(10))
def test_cell_sums_are_the_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    g = np.arange(0.0, 30.0, 0.35)
    samples = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    tops = rng.uniform(0.0, 30.0, (int(rng.integers(9, 60)), 2))
    radius = rng.uniform(1.0, 3.5, len(tops))
    got = cell_sums(samples, tops, radius, 3.5, 0.5)
    want = _reference(samples, tops, radius, 3.5, 0.5)
    for key in ("size", "bare", "sole", "loss"):
        assert np.array_equal(getattr(got, key), want[key]), key
    assert got.bare_total == want["bare_total"] > 0
    assert np.array_equal(got.centre[:, 0], want["cx"], equal_nan=True)
    has = got.bare > 0
    assert np.array_equal(got.hole[has, 0], want["hx"][has] / want["bare"][has])
