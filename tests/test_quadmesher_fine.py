"""The QuadMesher at fine resolution: the built-in pavilion at 0.1 m edges (about 5,000
quads) settles into a closed quad mesh of the size the sphere asks for, as even as the
coarse one (a run of about 80 s, marked slow: ./test.sh --fast leaves it out)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zora.apps.quadmesher import quadmesher


@pytest.mark.slow
def test_a_fine_pavilion_settles_even_and_of_the_right_size():
    """With the magnetic planes' reach in metres (0.25 m, 2.5 edges here) a band of rows
    was pulled onto each line: the edges beside it stretched, splits fired and the mesh
    settled with 6,361 quads (1.27 x the sphere's area over h^2), CV 0.155, 7.5 degrees.
    The reach is now a share of the edge length."""
    edge = 0.1
    m = quadmesher(edge_length=edge)
    assert m.run(until_stable=True, max_steps=12_000).stable
    metrics = m.metrics()
    mesher = m.find("mesher")
    assert metrics["all_quads"] and metrics["closed_manifold"]
    assert metrics["euler_characteristic"] == 2
    wanted = 4 * math.pi * mesher.target_radius ** 2 / edge ** 2
    assert 0.9 < metrics["faces"] / wanted < 1.1, metrics["faces"]
    assert abs(metrics["edge_length_mean_m"] / edge - 1.0) < 0.05
    assert metrics["edge_length_cv"] < 0.12
    assert metrics["angle_deviation_mean_deg"] < 6.0
    assert metrics["floor_alignment"] >= 0.99 and metrics["opening_alignment_min"] >= 0.99
    pos, _ = mesher.mesh_geometry()
    radius = np.linalg.norm(pos - mesher.scene().centre, axis=1)
    assert np.abs(radius / mesher.target_radius - 1.0).max() < 0.02
