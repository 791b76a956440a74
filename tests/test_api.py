"""The public API of issue 2, exactly as written there."""

from __future__ import annotations

import numpy as np

import zora
from zora.apps.examples.hanging_net import grid


def test_public_api_as_written():
    P, E = grid(5, 6, 1.0)
    m = zora.Model(dt=1e-3, integrator="velocity-verlet", seed=1)
    a = m.add(zora.Particle(position=(0, 0, 0), fixed=True))
    b = m.add(zora.Particle(position=(1.5, 0, 0), mass=2.0))
    s = m.add(zora.Spring(a, b, stiffness=50.0, damping=0.0, rest_length=1.0))
    m.add(zora.Gravity(b, acceleration=(0, 0, -9.81)))
    m.step()
    m.run(steps=1000)
    assert b.position.shape == (3,) and b.velocity.shape == (3,)
    b.position = (1.0, 0.0, 0.0)
    b.velocity = (0.0, 0.0, 0.0)
    assert np.array_equal(b.position, [1, 0, 0]) and s.stiffness == 50.0
    net = m.add(zora.ParticleGroup("net", positions=P))
    net[0].fixed = True
    assert len(net) == 30 and net.positions.shape == (30, 3) and net.fixed[0]
    assert m.find("net") is net
    edges = m.add(zora.SpringGroup("edges", net, pairs=E, stiffness=100.0, rest_length=1.0))
    m.add(zora.ViscousDrag(net, coefficient=0.1))
    m.run(steps=10)
    assert len(edges) == len(E) and m.step_count == 1011
    assert np.array_equal(net.positions[0], P[0])  # fixed
