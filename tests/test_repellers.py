"""Repellers, pressure and axis springs against hand-computed answers."""

from __future__ import annotations

import math

import pytest

import zora
from zora.physics.alignment import AxisSpring
from zora.physics.repellers import LineRepeller, PairRepeller, PointRepeller


def one_step_force(model, body, dt=1e-3):
    """The force on a body during one semi-implicit Euler step from rest (N)."""
    model.dt = dt
    before = body.velocity.copy()
    model.step()
    return (body.velocity - before) * body.mass / dt


def test_line_repeller_pushes_with_stiffness_times_overlap():
    m = zora.Model()
    p = m.add(zora.Particle(position=(5, 0.4, 0), radius=2.0))
    m.add(LineRepeller(p, [[0, 0], [10, 0]], [0], reach=0.5, radius_factor=0.25, stiffness=10))
    f = one_step_force(m, p)
    assert f == pytest.approx([0, 10 * (0.5 + 0.5 - 0.4), 0])
    assert p.pressure == pytest.approx(6.0)


def test_corner_pushes_from_both_walls_and_is_continuous():
    m = zora.Model()
    p = m.add(zora.Particle(position=(0.3, 0.2, 0)))
    square = [[0, 0], [10, 0], [10, 10], [0, 10]]
    m.add(LineRepeller(p, square, [0], closed=True, side="inside", reach=1.0, stiffness=1.0))
    f = one_step_force(m, p)
    assert f[:2] == pytest.approx([0.7, 0.8])


def test_wrong_side_is_pulled_back_inside():
    m = zora.Model()
    p = m.add(zora.Particle(position=(5, -0.5, 0)))
    m.add(LineRepeller(p, [[0, 0], [10, 0], [10, 10], [0, 10]], [0], closed=True,
                       side="inside", reach=1.0, stiffness=2.0))
    f = one_step_force(m, p)
    assert f[:2] == pytest.approx([0, 2.0 * 1.5])
    with pytest.raises(ValueError, match="needs closed=True"):
        LineRepeller(p, [[0, 0], [1, 0]], [0], side="inside")


def test_point_and_pair_repellers_are_equal_and_opposite():
    m = zora.Model()
    g = m.add(zora.Group("g"))
    a = g.add(zora.Particle(position=(0, 0, 0), radius=1.0))
    b = g.add(zora.Particle(position=(1.5, 0, 0), radius=1.0))
    m.add(PairRepeller(g, stiffness=4.0, scale=1.0))
    m.add(PointRepeller(b, [[3, 0]], reach=2.0, stiffness=1.0))
    fa, fb = a.velocity.copy(), b.velocity.copy()
    m.dt = 1e-3
    m.step()
    fa, fb = (a.velocity - fa) / 1e-3, (b.velocity - fb) / 1e-3
    assert fa[0] == pytest.approx(-4.0 * 0.5)
    assert fb[0] == pytest.approx(4.0 * 0.5 - 1.0 * 0.5)
    assert a.pressure == pytest.approx(2.0) and b.pressure == pytest.approx(2.5)


def test_axis_spring_pulls_back_and_limits_tilt():
    m = zora.Model(dt=0.01)
    top = m.add(zora.Particle(position=(0, 0, 5), fixed=True))
    foot = m.add(zora.Particle(position=(3, 0, 0)))
    s = m.add(AxisSpring(top, foot, stiffness=1.0, max_angle_deg=10, limit_stiffness=50.0,
                         axis=(0, 0, -1)))
    allowed = 5 * math.tan(math.radians(10))
    f = one_step_force(m, foot, dt=1e-4)
    assert f[0] == pytest.approx(-(1.0 * 3 + 50.0 * (3 - allowed)), rel=1e-3)
    m.add(zora.ViscousDrag(foot, coefficient=3.0))
    m.dt = 0.01
    m.run(steps=3000)
    assert s.tilt_deg() < 1e-3
