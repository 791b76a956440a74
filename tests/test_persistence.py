"""XML save and load: round trips, exact resume, user classes, atomic writes."""

from __future__ import annotations

import numpy as np
import pytest

import zora
from zora.apps.examples.hanging_net import hanging_net


def state_arrays(model):
    b = model.world.bodies
    return {k: b.col(k).copy() for k in ("pos", "vel", "q", "angmom")}


def assert_same_state(m1, m2):
    s1, s2 = state_arrays(m1), state_arrays(m2)
    for key in s1:
        assert np.array_equal(s1[key], s2[key]), key
    assert m1.time == m2.time and m1.step_count == m2.step_count


def resume_matches(build, n, k, tmp_path, each=None):
    """Run N, save, load, run M; compare with N+M straight through, bit for bit."""
    straight = build()
    straight.run(steps=n + k)
    first = build()
    first.run(steps=n)
    path = tmp_path / "state.xml"
    zora.save(first, path)
    resumed = zora.load(path)
    resumed.run(steps=k)
    assert_same_state(straight, resumed)
    if each is not None:
        each(straight, resumed)
    return straight, resumed


def test_hanging_net_resumes_bit_for_bit(tmp_path):
    resume_matches(lambda: hanging_net(rows=9, cols=7), 150, 150, tmp_path)


def test_resume_with_every_integrator_and_substeps(tmp_path):
    for integrator in ("velocity-verlet", "rk4"):
        resume_matches(lambda i=integrator: hanging_net(rows=4, cols=4, integrator=i), 40, 40,
                       tmp_path)
    def sub():
        m = hanging_net(rows=4, cols=4)
        m.substeps = 3
        return m
    resume_matches(sub, 30, 30, tmp_path)


class Wanderer(zora.Component, type_name="test.Wanderer"):
    """A user agent defined in the test: it uses the random generator and edits the tree."""

    swarm = zora.Property("ref", None, doc="the group it grows")
    rate = zora.Property("float", 0.3, min=0.0, max=1.0)
    born = zora.Property("int", 0, min=0)

    def __init__(self, swarm=None, **props):
        super().__init__(swarm=swarm, **props)

    def update(self, dt):
        m = self.model
        swarm = self.swarm
        if m.rng.random() < self.rate:
            p = swarm.add(zora.Particle(position=m.rng.normal(size=3), mass=1 + m.rng.random()))
            self.born += 1
            bodies = [c for c in swarm.members if isinstance(c, zora.Particle)]
            if bodies:
                other = bodies[int(m.rng.integers(len(bodies)))]
                swarm.add(zora.Spring(p, other, stiffness=5.0, damping=0.1))
        bodies = [c for c in swarm.members if isinstance(c, zora.Particle)]
        if len(bodies) > 12:
            swarm.remove(bodies[int(m.rng.integers(len(bodies)))])


def agent_model():
    m = zora.Model(dt=2e-3, seed=7)
    swarm = m.add(zora.Group("swarm"))
    for i in range(4):
        swarm.add(zora.Particle(position=(i, 0, 0)))
    m.add(zora.Gravity(swarm, acceleration=(0, 0, -1)))
    m.add(zora.ViscousDrag(swarm, coefficient=0.2))
    m.add(Wanderer(swarm=swarm, name="wanderer"))
    return m


def test_agents_with_random_generator_resume_bit_for_bit(tmp_path):
    def same_rng(a, b):
        assert a.rng.random() == b.rng.random()
        assert a.find("wanderer").born == b.find("wanderer").born > 0

    resume_matches(agent_model, 120, 120, tmp_path, each=same_rng)


def test_every_component_kind_round_trips(tmp_path):
    m = zora.Model(dt=1e-3, integrator="rk4", substeps=2, seed=3, name="kinds")
    block = m.add(zora.Block(position=(0, 0, 1), size=(1, 2, 3), mass=4.0,
                             angular_velocity=(0.1, 0.2, 0.3)))
    plane = m.add(zora.Plane(position=(0, 0, 0), size=(5, 5, 0), fixed=True))
    p = m.add(zora.Particle(position=(2, 0, 0), velocity=(0, 1, 0), mass=0.5))
    net = m.add(zora.ParticleGroup("net", positions=np.random.default_rng(1).random((5, 3))))
    m.add(zora.SpringGroup("links", net, pairs=[[0, 1], [1, 2], [3, 4]],
                           stiffness=[1.0, 2.0, 3.0], damping=0.5))
    m.add(zora.Spring(block, p, stiffness=7.0, anchor_a=(0.5, 0, 0)))
    m.add(zora.Spring(net, p, stiffness=2.0))  # group endpoint, rest lengths per member
    m.add(zora.Spring(net[2], plane, stiffness=1.5, anchor_b=(1, 1, 0)))  # member handle
    m.add(zora.Magnet(p, block, strength=-2.0, min_distance=0.2))
    m.add(zora.Gravity(m))
    m.add(zora.ViscousDrag(net, coefficient=0.3))
    m.run(steps=5)
    path = tmp_path / "kinds.xml"
    zora.save(m, path)
    m2 = zora.load(path)
    assert [type(c).__name__ for c in m2.walk()] == [type(c).__name__ for c in m.walk()]
    assert [c.uid for c in m2.walk()] == [c.uid for c in m.walk()]
    for c1, c2 in zip(m.walk(), m2.walk(), strict=True):
        for name, prop in c1.properties().items():
            if prop.saved and prop.kind != "ref":
                assert np.array_equal(getattr(c1, name), getattr(c2, name)), (c1, name)
    assert np.array_equal(m2.find("links").stiffnesses, [1.0, 2.0, 3.0])
    m.run(steps=20)
    m2.run(steps=20)
    assert_same_state(m, m2)
    from zora.io import validate_file

    assert validate_file(path) == []


def test_saved_file_is_compact_and_validates(tmp_path):
    from zora.io import validate_file

    m = hanging_net(rows=50, cols=40)
    path = tmp_path / "net.xml"
    zora.save(m, path)
    text = path.read_text()
    assert text.count("<component") == 4  # the arrays do not explode into elements
    assert validate_file(path) == []


def test_save_is_atomic(tmp_path, monkeypatch):
    import zora.io.writer as writer

    path = tmp_path / "state.xml"
    path.write_text("previous contents")

    def broken(model):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(writer, "to_bytes", broken)
    with pytest.raises(RuntimeError):
        writer.save(hanging_net(rows=3, cols=3), path)
    assert path.read_text() == "previous contents"
    assert [p.name for p in tmp_path.iterdir()] == ["state.xml"]  # no temporary left

    from zora.io.atomic import write_atomic

    def half(stream):
        stream.write(b"<zora")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(path, half)
    assert path.read_text() == "previous contents"


def test_unregistered_user_class_cannot_be_saved(tmp_path):
    class Anonymous(zora.Component):
        pass

    m = zora.Model()
    m.add(Anonymous())
    with pytest.raises(TypeError, match="has no type name"):
        zora.save(m, tmp_path / "x.xml")
    assert not (tmp_path / "x.xml").exists()
