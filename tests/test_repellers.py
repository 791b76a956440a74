"""Repellers, pressure and axis springs against hand-computed answers."""

from __future__ import annotations

import math

import numpy as np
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


def test_the_push_has_no_step_at_an_obtuse_corner():
    """Past the end of one side of an obtuse corner (here the built-in slab's 146-degree
    corner at (104, 30)) a point is still in front of the other side. The push of the side
    it leaves fades out before that line instead of stopping at it (a step of 4.8 N here
    kept a column top cycling for ever)."""
    from zora.physics.repellers import pushes_from_lines

    a = np.array([[104.0, 0.0], [104.0, 30.0]])
    b = np.array([[104.0, 30.0], [96.0, 42.0]])
    before = np.array([-1, 0])
    reach = np.full(2, 1.44)
    below, above = pushes_from_lines(np.array([[103.04, 30.0 - 1e-7], [103.04, 30.0 + 1e-7]]),
                                     a, b, before, reach)
    assert np.abs(below - above).max() < 1e-4
    # on the wedge's bisector, 0.8 m from the corner, both sides push in full, as in a
    # right-angled corner: 1.44 - 0.8 cos(16.85 deg) along each side's normal
    half = math.radians(180 - 146.31) / 2
    point = np.array([[104 - 0.8 * math.cos(half), 30 - 0.8 * math.sin(half)]])
    push = 1.44 - 0.8 * math.cos(half)
    normal = np.array([-12.0, -8.0]) / math.hypot(12.0, 8.0)
    expected = push * np.array([-1.0, 0.0]) + push * normal
    assert pushes_from_lines(point, a, b, before, reach[:1])[0] == pytest.approx(expected)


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


def test_a_clearance_holds_a_pressed_body_at_the_line_and_lets_it_settle():
    # a constant 5 N presses a particle towards a path along the x axis; the soft push
    # alone (1 N/m) would balance it 5 m inside its reach, the clearance holds it at
    # 0.5 m + 0.5 * radius, still, with no velocity into the line
    m = zora.Model(dt=0.01)
    p = m.add(zora.Particle(position=(5, 3, 0), velocity=(0.3, -2.0, 0), radius=0.4))
    m.add(zora.Gravity(p, acceleration=(0, -5.0, 0)))
    m.add(zora.ViscousDrag(p, coefficient=2.0))
    m.add(LineRepeller(p, [[0, 0], [10, 0]], [0], reach=1.0, stiffness=1.0,
                       clearance=[0.5], clearance_factor=0.5))
    limit = 0.5 + 0.5 * 0.4
    lowest = math.inf
    for _ in range(2000):
        m.step()
        lowest = min(lowest, p.position[1])
    assert lowest >= limit
    assert p.position[1] == pytest.approx(limit, abs=1e-5)
    assert p.velocity[1] >= 0.0
    result = m.run(until_stable=True, tolerance=1e-12, max_steps=5000)
    assert result.stable  # held at the line, it comes to rest


def test_a_clearance_puts_a_body_back_inside_its_polygon_and_leaves_held_ones():
    m = zora.Model(dt=0.01)
    outside = m.add(zora.Particle(position=(5, -0.5, 0), radius=0.2))
    held = m.add(zora.Particle(position=(-1, 5, 0), radius=0.2, fixed=True))
    square = [[0, 0], [10, 0], [10, 10], [0, 10]]
    for body in (outside, held):
        m.add(LineRepeller(body, square, [0], closed=True, side="inside", reach=0.0,
                           stiffness=0.0, clearance=[0.0], clearance_factor=1.0))
    m.step()
    assert outside.position[:2] == pytest.approx([5, 0.2], abs=1e-5)
    assert held.position[:2] == pytest.approx([-1, 5])


def test_a_body_where_two_clearances_meet_is_put_clear_of_both():
    # two paths crossing at right angles: a body pressed into the corner ends clear of
    # both, not just of the one it was moved off last
    m = zora.Model(dt=0.01)
    p = m.add(zora.Particle(position=(1.2, 1.1, 0)))
    m.add(zora.Gravity(p, acceleration=(-3.0, -4.0, 0)))
    m.add(zora.ViscousDrag(p, coefficient=1.0))
    m.add(LineRepeller(p, [[-5, 0], [5, 0], [0, -5], [0, 5]], [0, 2], reach=0.0,
                       stiffness=0.0, clearance=[1.0, 1.0]))
    for _ in range(500):
        m.step()
        assert min(abs(p.position[0]), abs(p.position[1])) >= 1.0
    assert p.position[:2] == pytest.approx([1.0, 1.0], abs=1e-5)


def test_a_body_in_a_narrow_wedge_of_two_clearances_is_put_clear_of_both():
    # two paths meeting at 15 degrees: a move off one lands inside the other, and each
    # round of moves takes off only cos^2(15 deg) of what is left; the body pressed into
    # the wedge ends clear of both where the wedge is wide enough (1/sin(7.5 deg) m in)
    m = zora.Model(dt=0.01)
    p = m.add(zora.Particle(position=(12.0, 0.0, 0)))
    m.add(zora.Gravity(p, acceleration=(-5.0, 0.3, 0)))
    m.add(zora.ViscousDrag(p, coefficient=1.0))
    rise = 20 * math.tan(math.radians(7.5))
    m.add(LineRepeller(p, [[0, 0], [20, rise], [0, 0], [20, -rise]], [0, 2], reach=0.0,
                       stiffness=0.0, clearance=[1.0, 1.0]))
    ux, uy = math.cos(math.radians(7.5)), math.sin(math.radians(7.5))
    for _ in range(400):
        m.step()
        x, y = p.position[:2]
        assert abs(x * uy - y * ux) >= 1.0 and abs(x * uy + y * ux) >= 1.0  # off both
    assert p.position[0] == pytest.approx(1 / uy, abs=1e-3)
    # and it stands still: the speed it loses is the one against its whole move back,
    # not against each line's normal in turn (that left 0.62 m/s into the wedge, each
    # step's move undone by the limits, and the model never came to rest)
    m.run(steps=600)
    assert np.abs(p.velocity).max() < 1e-9
    assert m.run(until_stable=True, tolerance=1e-20, max_steps=3000).stable


def test_a_limit_stops_motion_into_it_but_gives_none():
    # a body at rest inside a clearance is put out onto it with no speed (not kicked
    # out at its move over the step); one sliding along the line inside it keeps its
    # speed along the line
    m = zora.Model(dt=0.01)
    still = m.add(zora.Particle(position=(2, 0.3, 0)))
    sliding = m.add(zora.Particle(position=(6, -0.2, 0), velocity=(1.5, 0.4, 0)))
    for body in (still, sliding):
        m.add(LineRepeller(body, [[0, 0], [10, 0]], [0], reach=0.0, stiffness=0.0,
                           clearance=[1.0]))
    m.step()
    assert still.position[1] > 1.0 and still.position[1] == pytest.approx(1.0, abs=1e-5)
    assert np.array_equal(still.velocity, [0.0, 0.0, 0.0])
    assert sliding.position[1] == pytest.approx(-1.0, abs=1e-5)
    assert sliding.velocity == pytest.approx([1.5, 0.0, 0.0], abs=1e-12)


def test_a_clearance_is_saved_and_checked(tmp_path):
    m = zora.Model()
    p = m.add(zora.Particle(position=(0, 0.1, 0), name="p"))
    m.add(LineRepeller(p, [[0, 0], [10, 0]], [0], clearance=[0.5], clearance_factor=2.0,
                       name="wall"))
    path = tmp_path / "m.xml"
    zora.save(m, path)
    loaded = zora.load(path)
    wall = loaded.find("wall")
    assert wall.clearance.tolist() == [0.5]
    assert wall.clearance_factor == 2.0
    loaded.step()
    assert loaded.find("p").position[1] == pytest.approx(0.5, abs=1e-5)
    with pytest.raises(ValueError, match="clearance"):
        LineRepeller(p, [[0, 0], [10, 0]], [0], clearance=[-1.0])
    with pytest.raises(ValueError, match="clearance"):
        LineRepeller(p, [[0, 0], [10, 0]], [0], clearance=[0.5, 0.5])
