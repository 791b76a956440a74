"""The engine against known answers: oscillators, projectiles, drag, magnets, rigid bodies."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import crossings

import zora


def record(model, body, steps, what="position", axis=0):
    t = np.empty(steps + 1)
    x = np.empty(steps + 1)
    t[0], x[0] = model.time, getattr(body, what)[axis]
    for k in range(1, steps + 1):
        model.step()
        t[k], x[k] = model.time, getattr(body, what)[axis]
    return t, x


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["semi-implicit-euler", "velocity-verlet", "rk4"])
def test_undamped_period(oscillator, integrator):
    m, b = oscillator(integrator=integrator)
    period = 2 * math.pi * math.sqrt(2.0 / 50.0)
    t, x = record(m, b, int(6 * period / m.dt))
    ups = crossings(t, x - 1.0)
    measured = np.diff(ups).mean()
    assert abs(measured - period) / period < 1e-3


@pytest.mark.slow
def test_velocity_verlet_energy_drift(oscillator):
    """Verlet's energy error oscillates between 0 and (w dt)^2 / 4 (1e-4 here) and
    does not grow: the last ten of a hundred periods are no worse than the first ten."""
    m, b = oscillator(integrator="velocity-verlet", dt=4e-3)
    k, mass = 50.0, 2.0

    def energy():
        v = b.velocity
        return 0.5 * mass * v @ v + 0.5 * k * (b.position[0] - 1.0) ** 2

    e0 = energy()
    period = 2 * math.pi * math.sqrt(mass / k)
    eighth = round(period / m.dt / 8)
    errors = []
    for _ in range(800):  # 100 periods, eight samples each
        m.run(steps=eighth)
        errors.append(abs(energy() - e0) / e0)
    assert max(errors) < 1.2e-4
    assert max(errors[-80:]) < 1.05 * max(errors[:80])


def test_damped_amplitude_decay(oscillator):
    mass, c = 2.0, 0.4
    m, b = oscillator(integrator="rk4", damping=c, mass=mass, dt=4e-3)
    t, x = record(m, b, 3750)  # 15 s, 12 periods
    d = x - 1.0
    peaks = np.flatnonzero((d[1:-1] > d[:-2]) & (d[1:-1] >= d[2:])) + 1
    slope = np.polyfit(t[peaks], np.log(d[peaks]), 1)[0]
    expected = -c / (2 * mass)
    assert abs(slope - expected) / abs(expected) < 0.01


@pytest.mark.parametrize("integrator", ["velocity-verlet", "rk4"])
def test_projectile_exact_for_second_order_schemes(integrator):
    m = zora.Model(dt=0.01, integrator=integrator)
    p = m.add(zora.Particle(position=(0, 0, 10), velocity=(3, 0, 4)))
    m.add(zora.Gravity(p, acceleration=(0, 0, -9.81)))
    m.run(steps=100)
    t = m.time
    expected = np.array([3 * t, 0, 10 + 4 * t - 0.5 * 9.81 * t * t])
    assert np.allclose(p.position, expected, rtol=0, atol=1e-9)
    assert np.allclose(p.velocity, [3, 0, 4 - 9.81 * t], atol=1e-9)


def test_projectile_semi_implicit_euler_first_order():
    m = zora.Model(dt=0.001)
    p = m.add(zora.Particle(position=(0, 0, 0), velocity=(1, 0, 0)))
    m.add(zora.Gravity(p))
    m.run(steps=1000)
    # symplectic Euler: z_n = -g dt^2 n(n+1)/2 exactly
    n = 1000
    assert p.position[2] == pytest.approx(-9.81 * 1e-6 * n * (n + 1) / 2, rel=1e-12)
    assert p.position[0] == pytest.approx(1.0, rel=1e-12)


def test_terminal_velocity_under_drag():
    mass, c, g = 1.5, 2.0, 9.81
    m = zora.Model(dt=1e-3)
    p = m.add(zora.Particle(position=(0, 0, 100), mass=mass))
    m.add(zora.Gravity(p, acceleration=(0, 0, -g)))
    m.add(zora.ViscousDrag(p, coefficient=c))
    m.run(steps=15000)  # 15 s = 20 time constants m/c
    assert p.velocity[2] == pytest.approx(-mass * g / c, rel=1e-6)


def test_magnet_conserves_momentum_and_angular_momentum():
    m = zora.Model(dt=1e-3)
    a = m.add(zora.Particle(position=(-1, 0, 0), velocity=(0, -0.5, 0.1), mass=1.0))
    b = m.add(zora.Particle(position=(1, 0, 0), velocity=(0, 0.25, 0), mass=2.0))
    m.add(zora.Magnet(a, b, strength=2.0, min_distance=0.05))

    def totals():
        p = a.velocity * 1.0 + b.velocity * 2.0
        ang = np.cross(a.position, a.velocity * 1.0) + np.cross(b.position, b.velocity * 2.0)
        return p, ang

    p0, l0 = totals()
    m.run(steps=5000)
    p1, l1 = totals()
    assert np.allclose(p1, p0, atol=1e-12)
    assert np.allclose(l1, l0, atol=1e-11)
    assert np.linalg.norm(b.position - a.position) < 2.0  # they did attract


@pytest.mark.parametrize(("strength", "sign"), [(3.0, 1.0), (-3.0, -1.0)])
def test_magnet_force_law(strength, sign):
    m = zora.Model(dt=1e-4)
    a = m.add(zora.Particle(position=(0, 0, 0)))
    b = m.add(zora.Particle(position=(2, 0, 0)))
    m.add(zora.Magnet(a, b, strength=strength, min_distance=0.1))
    m.step()
    # one semi-implicit Euler step: v = F/m dt with |F| = |s| / d^2 towards b if attracting
    assert a.velocity[0] == pytest.approx(sign * abs(strength) / 4.0 * 1e-4, rel=1e-12)
    assert b.velocity[0] == pytest.approx(-a.velocity[0], rel=1e-12)
    close = zora.Model(dt=1e-4)
    c = close.add(zora.Particle(position=(0, 0, 0)))
    d = close.add(zora.Particle(position=(0.01, 0, 0)))
    close.add(zora.Magnet(c, d, strength=1.0, min_distance=0.1))
    close.step()
    assert c.velocity[0] == pytest.approx(1.0 / 0.01 * 1e-4, rel=1e-12)  # clamped at 0.1 m


@pytest.mark.parametrize("integrator", ["semi-implicit-euler", "velocity-verlet", "rk4"])
def test_off_centre_spring_turns_a_block_the_right_way(integrator):
    m = zora.Model(dt=1e-4, integrator=integrator)
    block = m.add(zora.Block(position=(0, 0, 0), size=(1, 1, 1), mass=1.0))
    anchor = m.add(zora.Particle(position=(3, 0.5, 0), fixed=True))
    # anchor at the block's +y face: a pull along +x turns it about -z
    m.add(zora.Spring(block, anchor, stiffness=10.0, rest_length=1.0,
                      anchor_a=(0, 0.5, 0)))
    steps = 100
    m.run(steps=steps)
    t = steps * m.dt
    force = 10.0 * (3.0 - 1.0)
    torque_z = -0.5 * force
    inertia_z = 1.0 * (1 + 1) / 12
    assert block.angular_velocity[2] < 0
    assert block.angular_velocity[2] == pytest.approx(torque_z / inertia_z * t, rel=0.02)
    assert block.velocity[0] == pytest.approx(force / 1.0 * t, rel=0.02)


@pytest.mark.parametrize("integrator", ["semi-implicit-euler", "velocity-verlet", "rk4"])
def test_free_block_keeps_angular_momentum(integrator):
    m = zora.Model(dt=1e-3, integrator=integrator)
    block = m.add(zora.Block(size=(1, 2, 3), mass=2.0, angular_velocity=(0.3, 1.0, -0.4)))

    def momentum():
        from zora.physics.rotation import momentum_from_omega

        inertia = zora.physics.rotation.box_inertia(2.0, np.array([1.0, 2.0, 3.0]))
        return momentum_from_omega(np.asarray(block.orientation), inertia,
                                   np.asarray(block.angular_velocity))

    l0 = momentum()
    q0 = block.orientation.copy()
    m.run(steps=3000)
    assert np.allclose(momentum(), l0, rtol=0, atol=1e-6 if integrator == "rk4" else 1e-12)
    assert not np.allclose(block.orientation, q0)  # it did turn
    assert np.linalg.norm(block.orientation) == pytest.approx(1.0, abs=1e-12)
    assert not np.allclose(block.angular_velocity, [0.3, 1.0, -0.4])  # and it precesses


def test_plane_normal_and_fixed_body_does_not_move():
    m = zora.Model(dt=1e-3)
    half = math.sqrt(0.5)
    plane = m.add(zora.Plane(position=(0, 0, 0), size=(4, 4, 0),
                             orientation=(half, half, 0, 0), fixed=True))
    m.add(zora.Gravity(plane))
    m.run(steps=10)
    assert np.allclose(plane.normal, [0, -1, 0], atol=1e-12)
    assert np.array_equal(plane.position, [0, 0, 0])


def test_group_endpoint_spring_ties_every_member_to_the_centre():
    m = zora.Model(dt=1e-3)
    centre = m.add(zora.Particle(position=(0, 0, 0), fixed=True))
    nodes = m.add(zora.ParticleGroup("nodes", positions=[[1, 0, 0], [0, 2, 0], [0, 0, 3]]))
    tie = m.add(zora.Spring(nodes, centre, stiffness=20.0, damping=2.0, rest_length=1.5))
    m.add(zora.ViscousDrag(nodes, coefficient=1.0))
    m.run(steps=20000)
    assert len(tie) == 3
    assert np.allclose(np.linalg.norm(nodes.positions, axis=1), 1.5, atol=1e-6)
    # the spring follows the group as it grows
    nodes.append([[0, 0, -4]])
    m.run(steps=20000)
    assert len(tie) == 4
    assert np.allclose(np.linalg.norm(nodes.positions, axis=1), 1.5, atol=1e-6)


def test_spring_rest_length_defaults_to_distance():
    m = zora.Model()
    a = m.add(zora.Particle(position=(0, 0, 0)))
    b = m.add(zora.Particle(position=(0, 3, 4)))
    s = m.add(zora.Spring(a, b, stiffness=1.0))
    assert s.rest_length == 5.0 and s.length == 5.0
    m.run(steps=100)
    assert np.allclose(a.velocity, 0) and np.allclose(b.velocity, 0)


def test_anchor_on_a_particle_is_rejected():
    m = zora.Model()
    a = m.add(zora.Particle())
    b = m.add(zora.Particle(position=(1, 0, 0)))
    with pytest.raises(ValueError, match="needs a rigid body"):
        m.add(zora.Spring(a, b, anchor_a=(0, 1, 0)))
