"""Run-time structural edits, stale handles, agents, determinism and the divergence guard."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

import zora
from zora.apps.examples.hanging_net import hanging_net


def test_table_swap_remove_keeps_rows_dense_and_ids_valid():
    from zora.physics.table import Table

    t = Table("t", {"x": (np.float64, (), 0.0)})
    ids = t.add(10, x=np.arange(10.0))
    t.remove(ids[[1, 4, 9]])
    t.validate()
    assert t.n == 7
    live = ids[[0, 2, 3, 5, 6, 7, 8]]
    assert np.array_equal(t.col("x")[t.rows(live)], [0, 2, 3, 5, 6, 7, 8])
    with pytest.raises(KeyError, match="removed"):
        t.rows(ids[[4]])
    new = t.add(4, x=[100.0, 101.0, 102.0, 103.0])
    t.validate()
    # the three freed slots are taken again, under new ids: the old ids stay dead
    assert t.slots == 11 and not np.isin(new, ids).any()
    assert not t.alive(ids[[1, 4, 9]]).any() and t.alive(new).all()
    assert np.array_equal(t.col("x")[t.rows(new)], [100.0, 101.0, 102.0, 103.0])
    with pytest.raises(KeyError):
        t.row(int(ids[4]))


def test_removing_one_row_at_a_time_leaves_the_table_a_batch_removal_leaves():
    """A single id takes a shorter path through ``remove``: rows, ids, free slots and
    stale ids end as with the batch, removal by removal."""
    from zora.physics.table import Table

    rng = np.random.default_rng(3)
    one, batch = (Table("t", {"x": (np.float64, (2,), 0.0)}) for _ in range(2))
    ids = one.add(40, x=rng.random((40, 2)))
    batch.add(40, x=one.col("x").copy())
    for k in rng.permutation(40)[:25].tolist():
        one.remove(int(ids[k]))
        batch.remove(ids[[k, k]])  # a repeated id: the batch path (it de-duplicates)
        one.validate()
        assert np.array_equal(one.ids[: one.n], batch.ids[: batch.n])
        assert np.array_equal(one.col("x"), batch.col("x"))
        assert np.array_equal(one._free, batch._free)
        with pytest.raises(KeyError):
            one.remove(int(ids[k]))
    assert np.array_equal(one.add(3), batch.add(3))


def test_derived_columns_follow_their_source_in_one_place():
    """A derived column (the inverse mass) is computed when rows are added and whenever
    its source is written; it cannot be set by itself. A particle's new mass reaches the
    integrator's inverse mass through it."""
    from zora.physics.table import Table

    t = Table("t", {"m": (np.float64, (), 1.0), "inv": (np.float64, (), 0.0)},
              derived={"inv": ("m", lambda m: 1.0 / m)})
    ids = t.add(3, m=[2.0, 4.0, 8.0])
    assert np.array_equal(t.col("inv"), [0.5, 0.25, 0.125])
    t.write("m", t.rows(ids[[1]]), 10.0)
    assert np.array_equal(t.col("inv"), [0.5, 0.1, 0.125])
    with pytest.raises(KeyError, match="derived"):
        t.write("inv", [0], 3.0)
    with pytest.raises(KeyError, match="derived"):
        t.add(1, inv=1.0)
    m = zora.Model(dt=0.01)
    p = m.add(zora.Particle(position=(0, 0, 0), mass=2.0))
    p.mass = 4.0
    row = m.world.bodies.row(p.id)
    assert m.world.bodies.col("inv_mass")[row] == 0.25
    block = m.add(zora.Block(position=(3, 0, 0), size=(1.0, 2.0, 3.0), mass=6.0))
    inertia = m.world.bodies.col("inertia")[m.world.bodies.row(block.id)]
    assert np.array_equal(m.world.bodies.col("inv_inertia")[m.world.bodies.row(block.id)],
                          1.0 / inertia)


def test_memory_follows_what_is_alive_over_many_edits():
    """Add/remove cycles on a net (benchmarks/memory.py runs 10,000): the id maps stay the
    size of the live model."""
    m = hanging_net(rows=10, cols=10)
    net, edges = m.find("net"), m.find("edges")
    bodies, springs = m.world.bodies, m.world.tables[zora.Spring]
    before = bodies.slots, springs.slots
    for cycle in range(2_000):
        new = net.append(np.array([[0.5, 0.5, -1.0]]))
        k = edges.connect([[int(new[0]), cycle % 100]])
        assert len(k) == 1
        if cycle % 100 == 0:
            m.step()
        net.remove_rows(new)
    m.step()
    m.world.validate()
    assert len(net) == 100 and len(edges) == 180
    assert (bodies.slots, springs.slots) == (before[0] + 1, before[1] + 1)
    assert len(bodies._row_of) <= 2 * bodies.slots and len(springs._row_of) <= 2 * springs.slots


def test_add_and_remove_during_a_run():
    m = zora.Model(dt=1e-3)
    bodies = [m.add(zora.Particle(position=(i, 0, 0))) for i in range(6)]
    springs = [m.add(zora.Spring(bodies[i], bodies[i + 1], stiffness=10.0))
               for i in range(5)]
    m.add(zora.Gravity(m))
    m.run(steps=10)
    keep = bodies[4].position.copy(), bodies[5].velocity.copy()
    m.remove(bodies[2])
    m.world.validate()
    assert m.world.bodies.n == 5
    # springs attached to the removed body went with it; the others remain
    assert springs[1].removed and springs[2].removed
    assert not springs[0].removed and not springs[3].removed
    assert np.array_equal(bodies[4].position, keep[0])
    assert np.array_equal(bodies[5].velocity, keep[1])
    with pytest.raises(zora.StaleHandleError, match="was removed"):
        bodies[2].position  # noqa: B018
    with pytest.raises(zora.StaleHandleError):
        bodies[2].position = (0, 0, 0)
    with pytest.raises(zora.StaleHandleError):
        springs[1].stiffness  # noqa: B018
    late = m.add(zora.Particle(position=(9, 9, 9)))
    m.add(zora.Spring(late, bodies[5], stiffness=5.0))
    m.run(steps=10)
    m.world.validate()
    assert m.world.bodies.n == 6 and m.world.tables[zora.Spring].n == 4


def test_bulk_group_rows_removed_take_their_springs():
    m = hanging_net(rows=4, cols=4)
    net, edges = m.find("net"), m.find("edges")
    handle, gone = net[10], net[5]  # 10 is free; corners 0, 3, 12, 15 are fixed
    m.run(steps=5)
    before = handle.position.copy()
    net.remove_rows([5])
    m.world.validate()
    assert len(net) == 15 and len(edges) == 24 - 4
    assert np.array_equal(handle.position, before)  # still its own particle
    assert handle.id == net[9].id  # which now sits at index 9
    with pytest.raises(zora.StaleHandleError):
        gone.position  # noqa: B018
    m.run(steps=5)
    assert not np.array_equal(handle.position, before)


class Splitter(zora.Component, type_name="test.Splitter"):
    """An agent that grows and prunes a group at random, as the applications will."""

    every = zora.Property("int", 3, min=1)

    def __init__(self, group, **props):
        super().__init__(**props)
        self._group = group

    def update(self, dt):
        m = self.model
        if m.step_count % self.every:
            return
        members = self._group.members
        if members and m.rng.random() < 0.4:
            victim = members[int(m.rng.integers(len(members)))]
            self._group.remove(victim)
            assert victim in self._group.members  # queued, not applied mid-update
        pos = m.rng.normal(size=3)
        p = self._group.add(zora.Particle(position=pos))
        assert p.model is None  # not applied yet


def agent_model(seed):
    m = zora.Model(dt=1e-3, seed=seed)
    swarm = m.add(zora.Group("swarm"))
    for i in range(5):
        swarm.add(zora.Particle(position=(i, 0, 0)))
    m.add(zora.Gravity(swarm))
    m.add(zora.ViscousDrag(swarm, coefficient=0.5))
    m.add(Splitter(swarm, name="splitter"))
    return m


def test_agents_edits_are_queued_and_applied_after_the_step():
    m = agent_model(seed=3)
    m.run(steps=60)
    m.world.validate()
    assert len(m.find("swarm")) == m.world.bodies.n > 5


def test_determinism_bit_identical():
    def final(build):
        m = build()
        m.run(steps=300)
        b = m.world.bodies
        return b.col("pos").copy(), b.col("vel").copy()

    for build in (lambda: hanging_net(rows=12, cols=9), lambda: agent_model(seed=11)):
        p1, v1 = final(build)
        p2, v2 = final(build)
        assert np.array_equal(p1, p2) and np.array_equal(v1, v2)
    p3, _ = final(lambda: agent_model(seed=12))
    assert p3.shape != p1.shape or not np.array_equal(p3, p1)


@pytest.mark.parametrize(("integrator", "substeps"),
                         [("semi-implicit-euler", 1), ("semi-implicit-euler", 3),
                          ("velocity-verlet", 1), ("rk4", 1)])
def test_divergence_stops_and_keeps_last_good_state(integrator, substeps):
    m = zora.Model(dt=0.5, integrator=integrator, substeps=substeps)
    a = m.add(zora.Particle(position=(0, 0, 0), fixed=True))
    nodes = m.add(zora.ParticleGroup("nodes", positions=[[1.2, 0, 0], [0, 1.3, 0]]))
    m.add(zora.Spring(nodes, a, stiffness=1e6, rest_length=1.0))
    last = None
    with pytest.raises(zora.SimulationDiverged) as info:
        for _ in range(2000):
            last = m.world.bodies.col("pos").copy(), m.step_count
            m.step()
    assert "non-finite" in str(info.value) and "nodes" in str(info.value)
    assert info.value.step == last[1] + 1
    assert np.array_equal(m.world.bodies.col("pos"), last[0])
    assert m.step_count == last[1]
    assert np.isfinite(m.world.bodies.col("vel")).all()
    # a run in another process (a pool, dask) sends it back as itself: it pickles
    again = pickle.loads(pickle.dumps(info.value))
    assert type(again) is zora.SimulationDiverged and str(again) == str(info.value)
    assert (again.step, again.component) == (info.value.step, info.value.component)


def test_run_until_stable_settles_the_net():
    m = hanging_net(rows=8, cols=8)
    result = m.run(until_stable=True, tolerance=1e-6, max_steps=50_000)
    assert result.stable and result.steps < 50_000
    assert result.kinetic_energy <= 1e-6 * 64
    z = m.find("net").positions[:, 2]
    assert z.min() < -0.5  # it sagged
    free = m.find("net").positions
    centre = free[(8 * 8) // 2 - 4]
    assert centre[2] == pytest.approx(z.min(), abs=0.2)  # deepest near the middle


def test_run_needs_a_stopping_rule():
    with pytest.raises(ValueError, match="steps"):
        zora.Model().run()


def test_a_group_relation_keeps_its_rows_when_members_come_and_go():
    """Appending to (or removing from) a group endpoint touches only the changed members'
    rows: the others keep the rest length taken when they were joined."""
    m = zora.Model()
    anchor = m.add(zora.Particle(position=(0, 0, 0), fixed=True))
    group = m.add(zora.ParticleGroup("g", positions=[[1, 0, 0], [0, 1, 0], [0, 0, 1]]))
    spring = m.add(zora.Spring(group, anchor, stiffness=2.0))
    m.step()
    group.positions = group.positions * 4.0  # pulled out: the springs now pull back
    group.append([[0, 0, 3.0]])
    m.step()
    assert np.allclose(spring.pair_rest_length, [1.0, 1.0, 1.0, 3.0])
    group.remove_rows([1])
    m.step()
    m.world.validate()
    assert np.allclose(spring.pair_rest_length, [1.0, 1.0, 3.0])
    assert len(spring) == 3 and m.world.tables[zora.Spring].slots == 4


_THREADS_SCRIPT = """
import hashlib, numba
from zora.apps.catalog import build_model
assert numba.config.NUMBA_NUM_THREADS >= 2, numba.config.NUMBA_NUM_THREADS
caller = numba.get_num_threads()
for name, steps in (("hanging-net", 300), ("quadmesher", 300), ("twister", 300)):
    digests = set()
    for threads in (1, 0, 2):
        _, m = build_model(name)
        m.threads = threads
        m.run(steps=steps)
        # the model's choice stays within its steps: the caller's setting is back
        assert numba.get_num_threads() == caller, (name, threads, numba.get_num_threads())
        digests.add(hashlib.sha256(m.world.bodies.col("pos").tobytes()).hexdigest())
    print(name, len(digests))
"""


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: one thread only")
def test_any_thread_count_gives_the_same_bits():
    """Model.threads changes speed only: one thread and all threads step alike, for every
    shipped model. In a process of its own with numba free to use every core, because
    ./test.sh gives each of its workers one thread (NUMBA_NUM_THREADS=1)."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", _THREADS_SCRIPT], env=env, text=True,
                         capture_output=True, timeout=1800)  # loaded machine
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["hanging-net", "1", "quadmesher", "1", "twister", "1"]


def test_a_body_is_a_group_of_one_with_the_same_rules_before_and_after_it_is_added():
    """A body's row lives in a table from the start (its own, then the world's): what is
    set before the model sees it obeys the same rules as after, and survives the move."""
    def made(add_first: bool) -> tuple:
        m = zora.Model()
        p = zora.Particle(position=(1.0, 2.0, 3.0), velocity=(1.0, 0.0, 0.0))
        block = zora.Block(size=(1.0, 2.0, 3.0), angular_velocity=(0.0, 0.0, 2.0))
        g = zora.ParticleGroup("g", positions=[[0, 0, 0], [1, 0, 0], [2, 0, 0]],
                               velocities=1.0)
        net = zora.ParticleGroup("net", positions=[[9, 9, 9], [0, 0, 0], [1, 0, 0],
                                                   [3, 0, 0]])
        springs = zora.SpringGroup("s", net, [[0, 1], [1, 2], [2, 3]], stiffness=3.0)
        parts = (p, block, g, net, springs)
        if add_first:
            for c in parts:
                m.add(c)
        p.fixed = True  # a fixed body stops
        block.mass = 4.0  # the momentum stays: the spin slows to a quarter
        g.remove_rows([0])
        g.append([[5.0, 0.0, 0.0]], masses=2.0)
        net.remove_rows([0])  # its spring goes with it; the others keep their nodes
        springs.disconnect([0])
        springs.connect([[0, 2]], stiffness=7.0)
        if not add_first:
            for c in parts:
                m.add(c)
        return (p.velocity.tolist(), p.position.tolist(), block.angular_velocity.tolist(),
                g.positions.tolist(), g.masses.tolist(), g.keys.tolist(),
                springs.pairs.tolist(), springs.stiffnesses.tolist(),
                springs.rest_lengths.tolist())

    before, after = made(False), made(True)
    assert before == after
    velocity, position, spin, positions, masses, keys, pairs, stiffness, rest = before
    assert velocity == [0.0, 0.0, 0.0] and position == [1.0, 2.0, 3.0]
    assert spin == [0.0, 0.0, 0.5]
    assert positions == [[1, 0, 0], [2, 0, 0], [5, 0, 0]] and masses == [1.0, 1.0, 2.0]
    assert keys == [1, 2, 3]
    assert pairs == [[1, 2], [0, 2]] and stiffness == [3.0, 7.0] and rest == [2.0, 3.0]
