"""The QuadMesher: the shape grammar's invariants, the growing mesh, scenes, exports."""

from __future__ import annotations

import itertools
import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
from conftest import settled_pavilion
from hypothesis import given, settings
from hypothesis import strategies as st

import zora
from zora.apps.quadmesher import quadmesher
from zora.apps.quadmesher.dipoles import DipoleSearch
from zora.apps.quadmesher.scene import SceneError, from_dict, pavilion, read, windows_spec
from zora.apps.quadmesher.shape import plane_forces, quad_shape_forces
from zora.apps.quadmesher.topology import QuadMesh, cube, rhombic_dodecahedron
from zora.cli import main


def check_closed_quad_manifold(mesh: QuadMesh) -> None:
    assert mesh.problems() == []
    assert mesh.euler() == 2
    faces = mesh.face_array()
    assert faces.shape[1] == 4 and all(len(set(f)) == 4 for f in faces.tolist())


def test_rhombic_dodecahedron():
    points, faces = rhombic_dodecahedron(1.5)
    mesh = QuadMesh(faces)
    assert len(points) == 14 and len(faces) == 12 and len(mesh.edges()) == 24
    check_closed_quad_manifold(mesh)
    assert sorted(mesh.valence(v) for v in mesh.nodes()) == [3] * 8 + [4] * 6
    assert np.allclose(np.linalg.norm(points, axis=1), 1.5)
    p = points[np.array(faces)]
    normals = np.cross(p[:, 1] - p[:, 0], p[:, 3] - p[:, 0])
    assert ((normals * p.mean(axis=1)).sum(axis=1) > 0).all()  # counter-clockwise outside


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["split", "collapse", "doublet", "rotate"]),
                          st.integers(0, 10_000), st.integers(0, 7)), max_size=60))
def test_grammar_keeps_a_closed_quad_manifold(ops):
    """And every edit keeps the mesh's two colours: the nodes it keeps keep theirs (all,
    or all swapped), the ends of every edge differ."""
    _, faces = rhombic_dodecahedron()
    mesh = QuadMesh(faces)
    fresh = 1000
    for op, pick, k in ops:
        ids = np.array(mesh.nodes())
        was = dict(zip(ids.tolist(), mesh.colours(ids).tolist(), strict=True))
        if op == "split":
            nodes = mesh.nodes()
            v = nodes[pick % len(nodes)]
            if mesh.split(v, k, fresh) is not None:
                fresh += 1
        elif op == "collapse" and len(mesh.faces) > 6:
            fids = sorted(mesh.faces)
            mesh.collapse(fids[pick % len(fids)], k % 2)
        elif op == "rotate":
            edges = mesh.edges()
            a, b = edges[pick % len(edges)].tolist()
            before = {v: mesh.valence(v) for v in mesh.nodes()}
            new = mesh.rotate(a, b, k)
            if new is not None:
                after = {v: mesh.valence(v) for v in mesh.nodes()}
                changed = {v: after[v] - before[v] for v in before if after[v] != before[v]}
                assert changed == {a: -1, b: -1, new[0]: 1, new[1]: 1}
                assert not mesh.has_edge(a, b) and mesh.has_edge(*new)
        else:
            nodes = [v for v in mesh.nodes() if mesh.valence(v) == 2]
            if nodes:
                mesh.remove_doublet(nodes[pick % len(nodes)])
        check_closed_quad_manifold(mesh)
        ids = np.array(mesh.nodes())
        colour = mesh.colours(ids)
        assert colour is not None
        kept = {was[v] ^ c for v, c in zip(ids.tolist(), colour.tolist(), strict=True)
                if v in was}
        assert len(kept) == 1


def test_a_sides_stops_take_the_colour_that_gives_its_count():
    """A side 1.7 edges long: one edge is 0.7 short (0.49 / 1.7 = 0.29 of miscount, 0.14
    at the weight 0.5), two are 0.3 too many (0.05, 0.03). The nearest node to its end
    gives one edge; a node of the other colour 0.3 edge lengths away (0.09) gives two,
    and is taken; 0.4 away (0.16) it is not. Without colours, the nearest nodes."""
    from zora.apps.quadmesher.stops import choose_stops, miscount

    assert miscount(1.7, 1) == pytest.approx(0.49 / 1.7)
    assert miscount(1.7, 0) == pytest.approx(0.09 / 1.7)
    assert miscount(0.4, 0) == pytest.approx(1.6**2)  # a chain has one edge at least
    marks = np.array([[0.0, 0.0, 0.0], [1.7, 0.0, 0.0]])
    ids, colour = np.array([10, 11, 12]), np.array([0, 1, 0])
    for away, stops in ((0.3, [10, 12]), (0.4, [10, 11])):
        pos = np.array([[0.0, 0.0, 0.0], [1.7, 0.0, 0.0], [1.7, away, 0.0]])
        assert choose_stops(marks, np.array([1.7]), False, pos, ids, colour, 1.0) == stops
        assert choose_stops(marks, np.array([1.7]), False, pos, ids, None, 1.0) == [10, 11]


def side_counts(mesher) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Every opening side's length (edge lengths, along the sphere), its chain's edges,
    and the colours of its two corner nodes told apart (1) or alike (0)."""
    from zora.apps.quadmesher.metrics import plane_curve

    ids = np.array(mesher.mesh.nodes())
    colour = dict(zip(ids.tolist(), mesher.mesh.colours(ids).tolist(), strict=True))
    ideal, edges, differ = [], [], []
    for k, (_, point, normal, arc) in enumerate(mesher.planes()):
        if arc is None:
            continue
        curve = plane_curve(mesher.scene(), point, normal, arc, count=200)
        ideal.append(np.linalg.norm(np.diff(curve, axis=0), axis=1).sum() / mesher.edge_length)
        chain = mesher._anchor_nodes[mesher._anchor_planes == k].tolist()
        edges.append(len(chain) - 1)
        differ.append(colour[chain[0]] ^ colour[chain[-1]])
    return np.array(ideal), np.array(edges), differ


@pytest.mark.slow
def test_corners_chosen_by_colour_give_the_sides_counts_nearer_their_lengths(settled):
    """Each side's chain has as many edges, odd or even, as its corner nodes' colours
    say. On the built-in pavilion at 0.4 m the nodes nearest the corners held sides
    1.5-1.7 edges long by one edge and the largest window's (3.5-3.8 edges) by three each:
    the sides' counts were off their lengths by 0.49 edges on average. With the corners
    chosen by colour (``parity_stops``, the default) they were off by 0.38; with the
    chains chosen once the planes have drawn the rows (``anchor_after``), by 0.35 (the
    nearest corners then happen to be of the right colours on this scene). With the
    stiffer edges (80 N/m) and diagonals (35 N/m): 0.51 with the nearest corners, 0.40
    by colour; with the strips cut to the mesh's mean edge (``strips_to_mean_edge``),
    0.53 and 0.35; with that strip one that brings the lines' counts nearer
    (``strips_by_lines``), 0.35 and 0.30."""
    path, _ = settled_pavilion(settled)
    ideal, edges, differ = side_counts(zora.load(path).find("mesher"))
    assert (edges % 2 == np.array(differ)).all()
    nearest = quadmesher()
    nearest.find("mesher").parity_stops = False
    nearest.find("mesher").anchor_after = 0.0  # as the nearest corners were chosen
    assert nearest.run(until_stable=True, max_steps=8000).stable
    ideal0, edges0, differ0 = side_counts(nearest.find("mesher"))
    assert (edges0 % 2 == np.array(differ0)).all()
    assert np.abs(edges0 - ideal0).mean() == pytest.approx(0.35, abs=0.01)
    assert np.abs(edges - ideal).mean() < 0.33


def test_two_colours_tell_a_chains_parity_and_a_torus_of_three_has_none():
    """A quad mesh of a sphere has two colours, so the number of edges of any chain
    between two nodes is odd or even with their colours; the 3 x 3 quad torus has a
    loop of three edges and no such colouring."""
    from scipy.sparse.csgraph import shortest_path

    from zora.apps.quadmesher.topology import positions_in

    mesh = QuadMesh(cube(1.0, cuts=3)[1])
    ids = np.array(mesh.nodes())
    colour = mesh.colours(ids)
    edges = mesh.edges()
    at = dict(zip(ids.tolist(), colour.tolist(), strict=True))
    assert all(at[a] != at[b] for a, b in edges.tolist())
    a, b = ids[0], ids[-1]
    e = positions_in(ids, edges)
    graph = np.zeros((len(ids), len(ids)))
    graph[e[:, 0], e[:, 1]] = graph[e[:, 1], e[:, 0]] = 1
    hops = shortest_path(graph, unweighted=True)
    assert hops[0, -1] % 2 == at[int(a)] ^ at[int(b)]
    torus = QuadMesh([(3 * y + x, 3 * y + (x + 1) % 3, 3 * ((y + 1) % 3) + (x + 1) % 3,
                       3 * ((y + 1) % 3) + x) for y in range(3) for x in range(3)])
    assert torus.colours(np.array(torus.nodes())) is None


def test_a_cut_cube_is_closed_with_eight_corners_of_three_faces():
    points, faces = cube(2.0, cuts=3)
    mesh = QuadMesh(faces)
    assert len(faces) == 6 * 9 and len(points) == 6 * 9 + 2
    check_closed_quad_manifold(mesh)
    assert sorted(mesh.valence(v) for v in mesh.nodes()) == [3] * 8 + [4] * (len(points) - 8)
    assert np.allclose(np.linalg.norm(points, axis=1), 2.0)
    p = points[np.array(faces)]
    normals = np.cross(p[:, 1] - p[:, 0], p[:, 3] - p[:, 0])
    assert ((normals * p.mean(axis=1)).sum(axis=1) > 0).all()  # counter-clockwise outside


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["strip", "split"]), st.integers(0, 10_000),
                          st.integers(0, 7)), max_size=25))
def test_a_strip_split_keeps_every_valence_and_a_closed_quad_manifold(ops):
    """Cutting a strip of n quads in two: V+n, E+2n, F+n, every old node keeps its
    valence and the new ones have four faces; on a mesh with node splits too (whose
    strips can cross themselves: those are not listed)."""
    _, faces = cube()
    mesh = QuadMesh(faces)
    fresh = 1000
    for op, pick, k in ops:
        if op == "split":
            nodes = mesh.nodes()
            if mesh.split(nodes[pick % len(nodes)], k, fresh) is not None:
                fresh += 1
            continue
        strips = mesh.strips()
        # every strip is closed: each face is entered by the edge the one before it left
        for found in strips:
            after = found[1:] + found[:1]
            for (_, (_, _, r, s)), (_, (p, q, _, _)) in zip(found, after, strict=True):
                assert (p, q) == (s, r)
        # each edge is crossed by one strip at most
        rungs = [frozenset(f[:2]) for found in strips for _, f in found]
        assert len(rungs) == len(set(rungs))
        if not strips:
            continue
        chosen = strips[pick % len(strips)]
        before = {v: mesh.valence(v) for v in mesh.nodes()}
        counts = len(mesh.nodes()), len(mesh.edges()), len(mesh.faces)
        mids = list(range(fresh, fresh + len(chosen)))
        fresh += len(chosen)
        mesh.split_strip(chosen, mids)
        n = len(chosen)
        assert (len(mesh.nodes()), len(mesh.edges()), len(mesh.faces)) == \
            (counts[0] + n, counts[1] + 2 * n, counts[2] + n)
        assert all(mesh.valence(v) == before[v] for v in before)
        assert all(mesh.valence(m) == 4 for m in mids)
        check_closed_quad_manifold(mesh)


def test_a_cube_cut_into_strips_is_the_cube_sphere():
    """Each of the six strips of the cube cut 2 x 2, cut in two once: every side is cut
    4 x 4, in twelve strips of sixteen quads, with the cube's eight corners the only
    nodes without four faces."""
    _, faces = cube(cuts=2)
    mesh = QuadMesh(faces)
    fresh = 100
    for a, b in [found[0][1][:2] for found in mesh.strips()]:
        strip = mesh.strip(a, b)
        mesh.split_strip(strip, list(range(fresh, fresh + len(strip))))
        fresh += len(strip)
    check_closed_quad_manifold(mesh)
    assert len(mesh.faces) == 6 * 16
    assert sorted(len(found) for found in mesh.strips()) == [16] * 12
    assert sum(mesh.valence(v) != 4 for v in mesh.nodes()) == 8


def test_split_and_collapse_are_inverse_in_counts():
    _, faces = rhombic_dodecahedron()
    mesh = QuadMesh(faces)
    v, e, f = len(mesh.nodes()), len(mesh.edges()), len(mesh.faces)
    new = mesh.split(8, 1, 99)
    assert (len(mesh.nodes()), len(mesh.edges()), len(mesh.faces)) == (v + 1, e + 2, f + 1)
    assert mesh.collapse(new, 0) is not None
    assert (len(mesh.nodes()), len(mesh.edges()), len(mesh.faces)) == (v, e, f)
    check_closed_quad_manifold(mesh)
    assert mesh.split(0, 0, 100) is None  # a node of three faces cannot split


def test_a_join_keeps_an_openings_corner_node_where_it_is():
    """A deformed quad joined along the diagonal that would take an opening's corner
    node keeps that node, at the corner; any other join merges the two midway."""
    model = quadmesher()
    mesher = model.find("mesher")
    mesh = mesher.mesh
    fid = min(mesh.faces)
    a, _, c, _ = mesh.faces[fid]
    mesher._anchor_nodes = np.array([c], dtype=np.int64)
    mesher._anchor_planes = np.array([1], dtype=np.int64)  # an opening's first side
    assert mesher.corner_nodes() == {c}
    pos = model.world.bodies.col("pos")
    at = pos[mesher.nodes.rows_of(np.array([a, c]))].copy()
    assert mesher._collapse(fid, 0, pos, mesher.corner_nodes())  # c would merge into a
    assert c in mesh.nodes() and a not in mesh.nodes()
    np.testing.assert_array_equal(model.world.bodies.col("pos")[mesher.nodes.rows_of(
        np.array([c]))][0], at[1])
    fid = min(mesh.faces)
    a, _, c, _ = mesh.faces[fid]
    pa, pc = (model.world.bodies.col("pos")[mesher.nodes.rows_of(np.array([v]))][0].copy()
              for v in (a, c))
    pos = model.world.bodies.col("pos")
    assert mesher._collapse(fid, 0, pos, set())
    assert a in mesh.nodes() and c not in mesh.nodes()
    np.testing.assert_allclose(model.world.bodies.col("pos")[mesher.nodes.rows_of(
        np.array([a]))][0], (pa + pc) / 2)
    check_closed_quad_manifold(mesh)


def assert_mesh_topology(metrics, edge_length):
    assert metrics["all_quads"] and metrics["closed_manifold"]
    assert metrics["euler_characteristic"] == 2
    assert abs(metrics["edge_length_mean_m"] - edge_length) / edge_length < 0.10
    assert metrics["sphere_distance_max"] < 0.01


# The issue's targets: edge-length CV < 0.15, mean corner-angle deviation < 8 degrees,
# alignment >= 90 %. The built-in pavilion at 0.4 m meets them all (CV 0.147, 6.7
# degrees, grown by strips). The rules are chaotic: over the built-in at 0.35-0.45 m and
# the lantern at 0.4-0.55 m (13 runs) CV spreads over 0.104-0.147 and the angle over
# 4.2-7.4 degrees (0.126-0.188 and 6.2-8.8 with the paper's growth), so the lantern
# (0.45 m: CV 0.135, 5.3 degrees) and the built-in at 0.45 m, coarser than its small
# windows allow (sides of 1.4-1.9 edges), are held to the top of the old spread:
# (scene, edge length) -> bounds
ALIGNED = {("", None): {"cv": 0.15, "angle": 8.0, "opening_min": 0.95},
           ("", 0.45): {"cv": 0.19, "angle": 9.0, "opening_min": 0.95},
           ("examples/scenes/lantern.json", None): {"cv": 0.185, "angle": 8.0,
                                                   "opening_min": 0.95}}


@pytest.mark.slow
@pytest.mark.parametrize(("scene", "edge"), list(ALIGNED))
def test_mesh_grows_aligns_and_settles(scene, edge, settled):
    if (scene, edge) == ("", None):  # the built-in pavilion: settled once for every test
        path, run = settled_pavilion(settled)
        m, stable = zora.load(path), run["stable"]
    else:
        m = quadmesher(scene=scene, edge_length=edge)
        stable = m.run(until_stable=True, max_steps=8000).stable
    assert stable
    mesher = m.find("mesher")
    # settled means past the edit window, the planes let go and the fold barrier on (the
    # lantern used to stop while still "aligning", its edits calm before the window shut)
    assert mesher.phase() == "settled" and mesher.frozen()
    assert mesher.radius == mesher.target_radius
    metrics = m.metrics()
    assert_mesh_topology(metrics, mesher.edge_length)
    assert metrics["folded_quads"] == 0  # the 0.45 m pavilion settled with 3 before
    assert metrics["faces"] > 12 * 10
    assert metrics["floor_alignment"] >= 0.9
    assert metrics["opening_alignment_mean"] >= 0.9
    reached = ALIGNED[scene, edge]
    assert metrics["opening_alignment_min"] >= reached["opening_min"]
    assert metrics["edge_length_cv"] < reached["cv"]
    assert metrics["angle_deviation_mean_deg"] < reached["angle"]
    # the anchored nodes lie on their planes: nine in ten within the alignment tolerance
    # (5 % of an edge), all within 10 % (where two planes meet, both pull)
    pos = m.world.bodies.col("pos")
    rows, points, normals = mesher.anchor_rows()
    assert len(rows) > 20
    off = np.abs(((pos[rows] - points) * normals).sum(axis=1))
    assert np.quantile(off, 0.9) < 0.05 * mesher.edge_length
    assert off.max() < 0.1 * mesher.edge_length


def test_the_fold_barrier_is_the_gradient_of_its_energy_and_unfolds_a_dart():
    """A sound quad feels nothing; a dart (one corner pushed across the diagonal between
    its neighbours) is pushed by minus the gradient of k/2 (gap - depth)^2, which sums to
    zero, and relaxing under it alone leaves no corner folded."""
    from zora.apps.quadmesher.boards import folded_corners
    from zora.apps.quadmesher.shape import fold_forces

    centre = np.array([0.0, 0.0, -1e6])  # a flat patch of a huge sphere: outside is +z
    rows = np.array([[0, 1, 2, 3]])
    k, gap = 1500.0, 0.04
    square = np.array([[0.0, 0, 0], [0.4, 0, 0], [0.4, 0.4, 0], [0, 0.4, 0]])
    force = np.zeros((4, 3))
    fold_forces(square, rows, centre, k, gap, force)
    assert not force.any()
    dart = square.copy()
    dart[1] = [0.25, 0.3, 0.0]  # across the diagonal 0-2: corner 1 turns inwards
    assert folded_corners(dart[None], centre)[0, 1]

    def energy(p: np.ndarray) -> float:
        total = 0.0
        for c in range(4):
            prv, nxt = p[(c + 3) % 4], p[(c + 1) % 4]
            e = (nxt - prv) / np.linalg.norm(nxt - prv)
            depth = np.dot(p[c] - prv, np.cross(e, [0.0, 0.0, 1.0]))
            total += 0.5 * k * max(gap - depth, 0.0) ** 2
        return total

    force = np.zeros((4, 3))
    fold_forces(dart, rows, centre, k, gap, force)
    numeric = np.zeros((4, 3))
    for i in range(4):
        for c in range(2):
            step = np.zeros((4, 3))
            step[i, c] = 1e-7
            numeric[i, c] = -(energy(dart + step) - energy(dart - step)) / 2e-7
    np.testing.assert_allclose(force, numeric, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(force.sum(axis=0), 0.0, atol=1e-9)
    p, v = dart.copy(), np.zeros((4, 3))
    for _ in range(2000):  # unit masses, damped, dt 0.01 s
        f = np.zeros((4, 3))
        fold_forces(p, rows, centre, k, gap, f)
        v = (v + 0.01 * (f - 5.0 * v)) * [1, 1, 0]
        p += 0.01 * v
    assert not folded_corners(p[None], centre).any()


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["", "examples/scenes/lantern.json"])
def test_mesh_without_alignment_meets_the_quality_targets(scene):
    m = quadmesher(scene=scene)
    m.find("mesher").align_edges = False
    assert m.run(until_stable=True, max_steps=8000).stable
    metrics = m.metrics()
    assert_mesh_topology(metrics, m.find("mesher").edge_length)
    assert metrics["edge_length_cv"] < 0.15
    assert metrics["angle_deviation_mean_deg"] < 8.0


def test_diagonal_forces_are_the_gradient_of_their_energy():
    """The diagonals' rest length follows the quad's edges, R = sqrt(a^2 + b^2); the
    diagonal springs and the coupling through the edges together are -grad of
    k/2 sum (|d| - R)^2, so they can do no net work round a closed path."""
    m = quadmesher()
    mesher = m.find("mesher")
    k = mesher.find("diagonals").stiffness
    rng = np.random.default_rng(3)
    p = np.array([[0, 0, 0], [1.0, 0.1, 0], [1.1, 0.9, 0.1], [-0.1, 1.2, 0]]) + \
        rng.normal(0, 0.05, (4, 3))

    def energy(q):
        e = np.linalg.norm(np.roll(q, -1, axis=0) - q, axis=1)
        rest = np.hypot((e[0] + e[2]) / 2, (e[1] + e[3]) / 2)
        d = [np.linalg.norm(q[2] - q[0]), np.linalg.norm(q[3] - q[1])]
        return k / 2 * sum((x - rest) ** 2 for x in d)

    e = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
    rest = np.hypot((e[0] + e[2]) / 2, (e[1] + e[3]) / 2)
    force = np.zeros((4, 3))
    for i, j in ((0, 2), (1, 3)):  # the springs, at the current rest length
        u = p[j] - p[i]
        f = k * (np.linalg.norm(u) - rest) * u / np.linalg.norm(u)
        force[i] += f
        force[j] -= f
    # the coupling alone (no midpoint connection), as the step adds it
    quad_shape_forces(p, np.arange(4)[None], 0.0, k, force)
    grad = np.zeros((4, 3))
    h = 1e-6
    for n in range(4):
        for c in range(3):
            dp = np.zeros((4, 3))
            dp[n, c] = h
            grad[n, c] = (energy(p + dp) - energy(p - dp)) / (2 * h)
    np.testing.assert_allclose(force, -grad, atol=1e-6)


def test_the_grammar_stops_and_the_planes_let_go_after_edit_time():
    m = quadmesher(edge_length=0.45)
    mesher = m.find("mesher")
    mesher.edit_time = 1.0
    m.run(until_stable=True, max_steps=8000)
    assert mesher.full_size_at > 0
    stop = mesher.full_size_at + mesher.planes_after + mesher.edit_time
    assert mesher.last_edit <= stop + 1e-9
    assert m.time > stop and mesher.find("shape").plane_stiffness == 0.0
    faces = mesher.mesh.face_array().copy()
    m.run(steps=300)
    np.testing.assert_array_equal(mesher.mesh.face_array(), faces)
    assert m.metrics()["opening_alignment_min"] >= 0.9  # the anchored paths hold it


@pytest.mark.parametrize(("edge", "noted"), [(1.0, True), (0.4, False)])
def test_openings_closer_than_an_edge_get_a_note(edge, noted):
    """Two windows side by side on a 3 m sphere, about 0.6 m apart at their nearest: with
    1 m edges they are under an edge apart and the note names both; with 0.4 m edges no
    note says so."""
    centre = np.array([0.0, 0.0, 1.0])
    spec = windows_spec(3.0, centre, edge, [(0.0, 20.0, 30.0, 25.0), (45.0, 20.0, 30.0, 25.0)])
    notes = [n for n in from_dict(spec).notes() if "apart; under 1" in n]
    assert len(notes) == noted
    if noted:
        assert notes[0].startswith("openings[0] and openings[1]: 0.6 edge lengths apart")


@pytest.mark.parametrize(("edge", "noted"), [(0.4, True), (0.2, False)])
def test_an_opening_closer_to_the_floor_than_an_edge_gets_a_note(edge, noted):
    """A window on a 3 m sphere whose centre is 1 m above the floor (the floor line at
    19.47 degrees below the centre), its lowest point 15.22 degrees below: 0.223 m
    above the floor line along the sphere, 0.56 edges at 0.4 m, 1.1 at 0.2 m."""
    spec = windows_spec(3.0, np.array([0.0, 0.0, 1.0]), edge, [(0.0, 0.0, 20.0, 30.0)])
    notes = [n for n in from_dict(spec).notes() if "floor" in n]
    assert notes == (["openings[0]: 0.5 edge lengths above the floor line; under 1, no row "
                      "of quads fits between them and a side or the floor may not be "
                      "followed (raise the opening or use shorter edges)"] if noted else [])


@pytest.mark.parametrize(("gap", "noted"), [(1.4, True), (1.25, True), (1.1, False),
                                            (2.0, False), (1.7, False)])
def test_a_gap_that_no_whole_number_of_quads_fits_gets_a_note(gap, noted):
    """Two windows 20 degrees apart in azimuth on a 3 m sphere, from 2 degrees below the
    centre's height to 22 above: their facing sides are nearest at the top corners,
    2 R cos 22 sin 10 = 0.9660 m apart. At an edge length making that ``gap`` edge
    lengths, a gap 20 % or more off both of the two nearest whole numbers of edges is
    noted, with what one and two edges across it would be."""
    metres = 2 * 3.0 * math.cos(math.radians(22)) * math.sin(math.radians(10))
    spec = windows_spec(3.0, np.array([0.0, 0.0, 1.0]), metres / gap,
                        [(0.0, 10.0, 20.0, 24.0), (40.0, 10.0, 20.0, 24.0)])
    notes = [n for n in from_dict(spec).notes() if "whole number of quads" in n]
    if not noted:
        assert notes == []
        return
    h = metres / gap
    assert notes == [f"openings[0] and openings[1]: {gap:.2f} edge lengths apart; no whole "
                     f"number of quads fits between them (1 edge across is "
                     f"{(gap - 1) * 100:.0f} % too long, 2 are {(1 - gap / 2) * 100:.0f} % "
                     f"too short), so the mesh's edges come out less even (a gap of 1 or 2 "
                     f"edge lengths, {h:.2f} or {2 * h:.2f} m, fits)"]


def test_misfit_is_how_far_the_nearer_whole_count_is():
    """1.4 edge lengths: one edge 40 % long, two 30 % short, so 0.3; a whole count fits
    exactly; under one edge length is not a gap quads can fit (a ValueError)."""
    from zora.apps.quadmesher.scene import misfit

    assert misfit(1.4) == pytest.approx(0.3)
    assert misfit(2.0) == 0.0 and misfit(1.0) == 0.0
    assert misfit(2.4) == pytest.approx(0.2)  # 20 % long as two, 20 % short as three
    with pytest.raises(ValueError, match="under one"):
        misfit(0.6)


@pytest.mark.parametrize(("sill", "noted"), [(1.5, True), (1.15, False), (2.05, False)])
def test_a_sill_that_no_whole_number_of_rows_fits_gets_a_note(sill, noted):
    """A window 30 degrees wide on a 3 m sphere whose lower corners are 5 degrees below the
    centre's height: its lowest point is its lower side's middle, on the great circle
    through them, atan(tan 5 / cos 15) = 5.175 degrees below; the floor line is 19.47
    degrees below (the centre 1 m up), so the sill is 0.7485 m along the sphere; at an
    edge length making that ``sill`` edge lengths."""
    lowest = math.atan(math.tan(math.radians(-5.0)) / math.cos(math.radians(15.0)))
    metres = 3.0 * (lowest - math.asin(-1.0 / 3.0))
    spec = windows_spec(3.0, np.array([0.0, 0.0, 1.0]), metres / sill,
                        [(0.0, 10.0, 30.0, 30.0)])
    notes = [n for n in from_dict(spec).notes() if "rows of quads" in n]
    assert notes == (["openings[0]: 1.50 edge lengths above the floor line; no whole "
                      "number of rows of quads fits below it (1 edge across is 50 % too "
                      "long, 2 are 25 % too short), so the mesh's edges come out less even "
                      "(a sill 1 or 2 edge lengths, 0.50 or 1.00 m up, fits)"]
                     if noted else [])  # 0.7485 m over 1.5 edge lengths: edges of 0.499 m


def test_small_openings_get_a_note_and_the_run_goes_on(capsys):
    scene = pavilion()
    small = [k for k, c in enumerate(scene.openings)
             if min(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)) < 2 * scene.edge_length]
    notes = scene.notes()
    # one note names them all (the built-in's four small windows were four lines)
    assert len(small) > 1 and len(notes) == 1
    assert [int(k) for k in re.findall(r"openings\[(\d+)\]", notes[0])] == small
    assert "edge lengths; under 2, their frames" in notes[0]
    scene.edge_length = 0.2
    assert scene.notes() == []
    assert main(["run", "quadmesher", "--steps", "2"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert [line for line in err if "note:" in line] == [f"zora run: note: {n}" for n in notes]
    assert main(["run", "quadmesher", "--steps", "2", "--set", "edge_length=0.2"]) == 0
    assert "note:" not in capsys.readouterr().err


def test_the_grammar_leaves_held_nodes_alone():
    """A node in the user's hand (dragged in the GUI) is never split, merged or removed."""
    m = quadmesher()
    m.run(steps=1020)  # growing: the grammar cuts strips at step 1,026
    mesher = m.find("mesher")
    ids = mesher.nodes._ids.copy()
    pos = m.world.bodies.col("pos")[m.world.bodies.rows(ids)].copy()
    m.world.hold(ids, pos)
    faces = mesher.mesh.face_array().copy()
    assert not mesher._edit_topology()
    np.testing.assert_array_equal(mesher.mesh.face_array(), faces)
    m.world.release(ids)
    assert mesher._edit_topology()  # and edits again once they are let go


def test_straight_chains_follow_grid_lines():
    from zora.apps.quadmesher.paths import ChainFinder

    mesh, points = cube_sphere(4)
    ids = np.array(mesh.nodes())
    finder = ChainFinder(mesh)
    cost = np.array([np.linalg.norm(points[a] - points[b]) for a, b in finder.edges.tolist()])
    # two nodes on the equator of the cube (z = 0 grid line), a quarter turn apart
    eq = [v for v in ids if abs(points[v][2]) < 1e-9]
    a = min(eq, key=lambda v: np.linalg.norm(points[v] - [1, 0, 0]))
    b = min(eq, key=lambda v: np.linalg.norm(points[v] - [0, 1, 0]))
    chain = finder.chain(cost, a, b, turn_cost=10.0)
    assert chain[0] == a and chain[-1] == b
    assert all(abs(points[v][2]) < 1e-9 for v in chain)  # along the grid line
    corners = {(f[k - 1], f[k], f[(k + 1) % 4]) for f in mesh.faces.values() for k in range(4)}
    turns = sum((x, y, z) in corners or (z, y, x) in corners
                for x, y, z in zip(chain, chain[1:], chain[2:], strict=False))
    assert turns == 0
    assert finder.chain(cost, a, a, 1.0) == [a]
    # without a price for turning, the same two nodes are joined as briefly, by any route
    assert len(finder.chain(cost, a, b, turn_cost=0.0)) == len(chain)


def test_a_line_chain_runs_through_its_stops_in_turn_and_never_round_over_the_others():
    """The equator of a cube sphere through four stops, the short way between the first
    two dear (30 an edge, as over nodes off the plane): the way round over the other
    stops (12 edges of 1) was cheaper, and the rest of the line then had no way back
    but off it; with the detour on the other stops, each stretch takes its own part."""
    from zora.apps.quadmesher.paths import ChainFinder

    mesh, points = cube_sphere(4)
    finder = ChainFinder(mesh)
    ends = np.array([[points[a], points[b]] for a, b in finder.edges.tolist()])
    on_line = (np.abs(ends[:, :, 2]) < 1e-9).all(axis=1)
    angle = np.arctan2(ends[:, :, 1], ends[:, :, 0]).mean(axis=1)  # first quarter: 0-90 deg
    cost = np.where(on_line, 1.0, 1000.0)
    cost[on_line & (angle > 0) & (angle < np.pi / 2)] = 30.0
    equator = [v for v in mesh.nodes() if abs(points[v][2]) < 1e-9]
    stops = [min(equator, key=lambda v, d=d: np.linalg.norm(points[v] - d))
             for d in ([1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0])]
    stops.append(stops[0])
    assert len(finder.chain(cost, stops[0], stops[1], 0.0)) == 13  # round the back
    chain = finder.through(cost, stops, 0.0, np.full(len(cost), 100.0))
    assert len(chain) == 16 + 4  # each stretch's 5 nodes, its ends shared
    assert all(abs(points[v][2]) < 1e-9 for v in chain)
    at = [i for i, v in enumerate(chain) if v in stops]
    assert [chain[i] for i in at] == [stops[0], stops[1], stops[1], stops[2], stops[2],
                                      stops[3], stops[3], stops[0]]
    # with no detour the first stretch runs round over the other stops
    loose = finder.through(cost, stops, 0.0, np.zeros(len(cost)))
    assert {stops[2], stops[3]} <= set(loose[:13])


def test_try_rotate_and_undo_put_the_mesh_back_exactly():
    mesh, _ = cube_sphere(3)
    before = (dict(mesh.faces), {v: set(f) for v, f in mesh._around.items()}, mesh._next)
    for a, b in mesh.edges().tolist()[:40]:
        for turn in (0, 1):
            gain = mesh.rotation_gain(a, b, turn)
            record = mesh.try_rotate(a, b, turn)
            assert (record is None) == (gain is None)
            if record is None:
                continue
            assert record[0] == gain[1] and mesh.has_edge(*gain[1])
            check_closed_quad_manifold(mesh)
            mesh.undo(record)
            assert (dict(mesh.faces), {v: set(f) for v, f in mesh._around.items()},
                    mesh._next) == before


def test_a_pair_of_turns_cancels_a_moved_dipole_pair():
    """Turn a regular edge (two nodes of valence 3, two of 5 appear), then move one 3-5
    pair off with a turn that changes nothing in number: one turn no longer undoes it,
    the best pair of turns does."""
    mesh, _ = cube_sphere(6)
    base = mesh.irregularity()
    assert base == 8  # the cube's corners
    regular = [tuple(e) for e in mesh.edges().tolist()
               if all(mesh.valence(n) == 4 for v in e for n in [v, *mesh.fan(v)[1]])]
    a, b = regular[len(regular) // 2]
    mesh.rotate(a, b, 0)
    assert mesh.irregularity() == base + 4
    moved = next((x, y, t) for x, y in mesh.edges().tolist() for t in (0, 1)
                 if (g := mesh.rotation_gain(x, y, t)) is not None and g[0] == 0 and
                 len({x, y, *g[1]} & {v for v in mesh.nodes() if mesh.valence(v) != 4}) >= 2)
    mesh.rotate(*moved)
    assert mesh.irregularity() == base + 4
    gains = [mesh.rotation_gain(x, y, t) for x, y in mesh.edges().tolist() for t in (0, 1)]
    assert min(g[0] for g in gains if g is not None) > -4
    best = DipoleSearch(mesh, lambda *nodes: True, set()).best()
    assert best is not None and best[0] == -4
    for x, y, t in best[1:]:
        assert mesh.rotate(x, y, t) is not None
    assert mesh.irregularity() == base
    check_closed_quad_manifold(mesh)
    assert DipoleSearch(mesh, lambda *nodes: True, set()).best() is None


@pytest.mark.parametrize("seed", range(4))
def test_the_dipole_search_makes_the_pairs_a_full_scan_would(seed):
    """After each pair made, the search scores again only the edges near it; the pair it
    gives next is the one a search scoring every edge of the mesh gives."""
    mesh, points = cube_sphere(8)
    rng = np.random.default_rng(seed)
    for _ in range(60):  # scatter irregular nodes: random turns
        edges = mesh.edges()
        a, b = edges[rng.integers(len(edges))].tolist()
        mesh.rotate(a, b, int(rng.integers(2)))
    check_closed_quad_manifold(mesh)
    far = {v for v in mesh.nodes() if points[v][2] > 0.9}  # a rule on lengths, as the mesher's

    def allowed(a, b, c, e):
        return np.linalg.norm(points[c] - points[e]) < 1.2

    blocked = set(list(far)[:5])
    search = DipoleSearch(mesh, allowed, blocked)
    made = 0
    for _ in range(40):
        best = search.best()
        assert best == DipoleSearch(mesh, allowed, set(blocked), full=True).best()
        if best is None:
            break
        before = mesh.irregularity()
        search.make(best)
        assert mesh.irregularity() == before + best[0] < before
        made += 1
    assert made >= 5
    check_closed_quad_manifold(mesh)


def test_the_direction_field_runs_along_the_floor_and_the_openings():
    from zora.apps.quadmesher.field import SIDE_REACH, cross_field

    m = quadmesher()
    mesher = m.find("mesher")
    scene = mesher.scene()
    normals, arcs = mesher.field_sides()
    reach = SIDE_REACH * scene.edge_length

    def field_at(points):
        return cross_field(scene.centre, normals, arcs, reach, np.atleast_2d(points))

    # far from every opening: horizontal (angle 0); it lets go at the poles
    _, _, u, w = field_at(scene.centre + scene.radius * np.array([0.0, 0.04, -0.999]))
    assert w[0] < 0.01  # near the bottom pole it lets go
    below = scene.centre + scene.radius * np.array([np.cos(-1.2), 0, np.sin(-1.2)])
    east, north, u, w = field_at(below)
    assert abs(u[0] - 1) < 1e-9 and w[0] > 0.1
    assert abs(east[0] @ [0, 0, 1]) < 1e-12 and north[0][2] > 0
    # on an opening's side, halfway along: the cross holds the side's direction
    for k, (_, _, normal, arc) in enumerate(mesher.planes()):
        if arc is None:
            continue
        mid = arc.mean(axis=0) - scene.centre
        mid = scene.centre + scene.radius * mid / np.linalg.norm(mid)
        east, north, u, w = field_at(mid)
        side = np.cross(normal, (mid - scene.centre) / scene.radius)
        z = complex(side @ east[0], side @ north[0])
        off = abs(np.angle(u[0] / (z / abs(z)) ** 4)) / 4  # blended with its neighbours
        assert np.degrees(off) < 2.0, k
        assert w[0] == pytest.approx(1.0)


def test_alignment_forces_turn_edges_towards_the_field():
    """A square on the equator turned by 10 degrees is turned back: the forces sum to
    zero, and their work on a small turn is the change of the alignment energy (to 2 %:
    the forces leave out how the field itself changes from point to point, here 0.5 %)."""
    from zora.apps.quadmesher.field import add_alignment_forces, cross_field

    centre, radius, h, k = np.zeros(3), 2.0, 0.4, 80.0
    empty = (np.zeros((0, 3)), np.zeros((0, 3, 2)))

    def square(turn):
        c, s = np.cos(turn), np.sin(turn)
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * h / 2
        ey = corners @ np.array([[c, s], [-s, c]])  # (east, up) offsets
        return np.column_stack([np.full(4, radius), ey[:, 0], ey[:, 1]])

    def energy(p):  # -k h^2 w cos(4 phi) / 32 per side of one quad, in the frame of its middle
        d = np.roll(p, -1, axis=0) - p
        east, north, u, w = cross_field(centre, *empty, 1.0, p + d / 2)
        z = (d * east).sum(axis=1) + 1j * (d * north).sum(axis=1)
        return (-k * h ** 2 / 32 * w * ((z / abs(z)) ** 4 * np.conj(u)).real).sum()

    turn = np.radians(10.0)
    p = square(turn)
    state = SimpleNamespace(pos=p.copy(), force=np.zeros((4, 3)))
    add_alignment_forces(k, h, centre, empty, state, np.arange(4)[None])
    np.testing.assert_allclose(state.force.sum(axis=0), 0.0, atol=1e-12)
    step = 1e-5
    work = (state.force * (square(turn + step) - square(turn - step))).sum()
    assert work < 0  # the forces turn it back towards 0
    assert work == pytest.approx(-(energy(square(turn + step)) - energy(square(turn - step))),
                                 rel=0.02)


def test_a_flattened_chain_step_is_turned_straight():
    """A chain x-b-c-y that steps up one row (turning at b and back at c) and that its
    plane has pulled flat becomes x-y: squeezed into 1.2 edge lengths, or spanning two
    with its step edge folded back along the line, as the planes leave them (the
    built-in at 0.15 m had four, each a frame with a corner 80 degrees off square). The
    same step at its grid place (2.2 edge lengths, its step edge across the line) is
    kept. Files saved before the step edge's angle was looked at (``step_riser_angle``
    absent: 0, and ``step_reach`` 1.5 then) keep the folded step, as they did."""
    from zora.apps.quadmesher.mesher import QuadMesher

    def at(points, u, v):  # the node at (u, v) on the cube's z = +1 side
        return next(k for k, p in points.items() if np.allclose(p, [u, v, 1.0]))

    cases = {"squeezed": ((-0.3, -0.05, 0.05, 0.3), 45.0, 3.0, True),
             "folded": ((-0.5, 0.1, -0.1, 0.5), 45.0, 3.0, True),
             "folded, saved before": ((-0.5, 0.1, -0.1, 0.5), 0.0, 1.5, False),
             "at its grid place": (None, 45.0, 3.0, False)}
    for name, (line, riser_angle, reach, straightened) in cases.items():
        mesh, points = cube_sphere(4)
        x, b, c, y = (at(points, *q) for q in ((-0.5, 0), (0, 0), (0, 0.5), (0.5, 0.5)))
        pos = np.array([points[k] for k in range(len(points))])
        if line is not None:  # on the line v = 0.25
            for k, u in zip((x, b, c, y), line, strict=True):
                pos[k] = [u, 0.25, 1.0]
        bodies = SimpleNamespace(col=lambda name, pos=pos: pos)
        fake = SimpleNamespace(mesh=mesh, model=SimpleNamespace(world=SimpleNamespace(
            bodies=bodies)), nodes=SimpleNamespace(rows_of=np.asarray),
            _values={"edge_length": 0.5, "step_reach": reach,
                     "step_riser_angle": riser_angle},
            _anchor_nodes=np.array([x, b, c, y]), _anchor_planes=np.ones(4, dtype=int),
            planes=lambda: [None, (None, None, None, np.zeros((2, 3)))])
        assert QuadMesher._straighten_steps(fake, set()) is straightened, name
        check_closed_quad_manifold(mesh)
        if straightened:
            assert mesh.has_edge(x, y) and not mesh.has_edge(b, c)
            assert [mesh.valence(v) for v in (x, b, c, y)] == [5, 3, 3, 5]
        else:
            assert mesh.has_edge(b, c) and not mesh.has_edge(x, y)


def cube_sphere(n: int) -> tuple[QuadMesh, dict[int, np.ndarray]]:
    """A cube's surface cut into n x n quads per side (nodes at grid points, merged)."""
    index: dict[tuple, int] = {}
    points: dict[int, np.ndarray] = {}

    def node(p: np.ndarray) -> int:
        key = tuple(np.round(p, 9))
        if key not in index:
            index[key] = len(index)
            points[index[key]] = np.asarray(p, float)
        return index[key]

    faces = []
    t = np.linspace(-1, 1, n + 1)
    for axis in range(3):
        for sign in (-1, 1):
            u, v = [a for a in range(3) if a != axis]
            for i in range(n):
                for j in range(n):
                    quad = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        p = np.zeros(3)
                        p[axis], p[u], p[v] = sign, t[i + di], t[j + dj]
                        quad.append(node(p))
                    pts = np.array([points[q] for q in quad])
                    normal = np.cross(pts[1] - pts[0], pts[3] - pts[0])
                    faces.append(quad if normal @ pts.mean(0) > 0 else quad[::-1])
    mesh = QuadMesh(faces)
    check_closed_quad_manifold(mesh)
    return mesh, points


@pytest.mark.slow
def test_resume_is_exact_through_topology_edits_and_alignment(tmp_path):
    straight = quadmesher()
    straight.run(steps=1650)
    first = quadmesher()
    first.run(steps=1000)  # strips cut at step 1,026, the chains anchored at 1,453
    assert len(first.find("mesher")._anchor_nodes) == 0
    zora.save(first, tmp_path / "s.xml")
    resumed = zora.load(tmp_path / "s.xml")
    resumed.run(steps=650)
    mesher = resumed.find("mesher")
    assert mesher.last_edit > first.time and len(mesher._anchor_nodes) > 0
    for key in ("anchor_nodes", "anchor_planes"):  # node indices and planes
        np.testing.assert_array_equal(mesher.get_property(key),
                                      straight.find("mesher").get_property(key))
    assert np.array_equal(straight.world.bodies.col("pos"), resumed.world.bodies.col("pos"))
    assert np.array_equal(straight.find("mesher").mesh.face_array().shape,
                          resumed.find("mesher").mesh.face_array().shape)
    # the edits reuse the rows they free: the id maps stay the size of the live mesh
    # (ids were never reused once: 48,299 spring ids for 1,587 springs after 1,500 steps)
    for table in (straight.world.bodies, straight.world.tables[zora.Spring]):
        assert table.slots < 1.2 * table.n


def test_the_edges_rest_over_the_mean_edge_once_the_edits_stop_and_resume_exactly(tmp_path):
    """Until the edit window closes the edges pull towards the target edge length (0.4
    m); from then on towards ``rest_edge_ratio`` (1.05) times the mesh's mean edge at
    that moment, held in ``rest_edge`` (m) so that a run saved in its last relaxation
    resumes with the same bits."""
    model = quadmesher()
    mesher = model.find("mesher")
    edges = model.find("edges")
    model.run(steps=2400)  # the window closes at 25 s, step 2,500
    while mesher.rest_edge == 0:
        assert float(edges.rest_lengths.max()) == mesher.edge_length
        before = float(edges.lengths.mean())  # the mesh's mean edge
        model.run(steps=1)
        assert model.step_count < 4000
    assert mesher.frozen()
    assert mesher.rest_edge == pytest.approx(mesher.rest_edge_ratio * before, rel=1e-3)
    assert (edges.rest_lengths == mesher.rest_edge).all()
    model.run(steps=50)
    zora.save(model, tmp_path / "rest.xml")
    resumed = zora.load(tmp_path / "rest.xml")
    assert resumed.find("mesher").rest_edge == mesher.rest_edge
    model.run(steps=150)
    resumed.run(steps=150)
    assert np.array_equal(model.world.bodies.col("pos"), resumed.world.bodies.col("pos"))


@pytest.mark.slow
def test_edges_that_rest_over_the_mean_edge_even_it_out_at_some_cost_in_angle(settled):
    """The built-in at 0.4 m, its last relaxation towards the target edge length
    (``rest_edge_ratio`` 0): CV 0.1163, 5.51 degrees; towards 1.05 times the mean edge
    then (the default): CV 0.1155, 5.64 degrees; at 1.1, 0.1146 and 5.84. Over the 240
    runs of docs/quadmesher-notes.md 1.05 took the runs at every target from 163 to 166,
    1.1 to 174 (but 59 of 80 held-out runs against 61; 1.05: 62)."""
    target = quadmesher()
    target.find("mesher").rest_edge_ratio = 0.0
    assert target.run(until_stable=True, max_steps=8000).stable
    default = zora.load(settled_pavilion(settled)[0])  # the default's settled run
    assert default.find("mesher").rest_edge_ratio == 1.05
    found = []
    for model in (target, default):
        metrics = model.metrics()
        assert metrics["floor_alignment"] == 1.0 and metrics["opening_alignment_min"] == 1.0
        assert metrics["sphere_distance_max"] < 0.002 * 2.0
        found.append((metrics["edge_length_cv"], metrics["angle_deviation_mean_deg"]))
    (cv0, angle0), (cv, angle) = found
    assert cv0 == pytest.approx(0.1163, abs=5e-4) and angle0 == pytest.approx(5.51, abs=0.01)
    assert cv == pytest.approx(0.1155, abs=5e-4) and angle == pytest.approx(5.64, abs=0.01)


def test_a_file_from_before_the_growth_by_strips_resumes_growing_by_nodes(tmp_path):
    """A file without ``growth`` was made by the paper's growth (the only one then): it
    loads with growth="nodes" and resumes exactly. With the new default, a mesh grown by
    node splits went on by strips, whose strips crossed themselves, and the run stopped
    degenerate at step 1,203 (52 faces)."""
    from lxml import etree

    straight = quadmesher(growth="nodes")
    straight.run(steps=600)
    first = quadmesher(growth="nodes")
    first.run(steps=300)  # growing
    zora.save(first, tmp_path / "new.xml")
    tree = etree.parse(str(tmp_path / "new.xml"))
    mesher_el = tree.find(".//component[@name='mesher']")
    assert mesher_el.attrib.pop("growth") == "nodes"  # as files were before
    tree.write(str(tmp_path / "old.xml"))
    resumed = zora.load(tmp_path / "old.xml")
    assert resumed.find("mesher").growth == "nodes"
    assert zora.load(tmp_path / "new.xml").find("mesher").growth == "nodes"
    resumed.run(steps=300)
    assert np.array_equal(straight.world.bodies.col("pos"), resumed.world.bodies.col("pos"))
    # a file that says strips is read as strips
    zora.save(quadmesher(), tmp_path / "strips.xml")
    assert zora.load(tmp_path / "strips.xml").find("mesher").growth == "strips"


def test_a_file_from_before_the_corners_by_colour_keeps_the_nearest_corners(tmp_path):
    """A file without ``parity_stops`` chose the nearest node to each corner, and resumes
    doing so; one without ``split_stop`` split until its edit window closed, and goes on
    so; one without ``floor_rows`` chose corners without the rows to the floor; one
    without ``anchor_after`` chose the chains as the planes switched on; a file that has
    them keeps their values."""
    from lxml import etree

    model = quadmesher()
    model.run(steps=10)
    zora.save(model, tmp_path / "new.xml")
    tree = etree.parse(str(tmp_path / "new.xml"))
    mesher_el = tree.find(".//component[@name='mesher']")
    assert mesher_el.attrib.pop("parity_stops") == "true"
    assert float(mesher_el.attrib.pop("split_stop")) == 1.0
    assert float(mesher_el.attrib.pop("floor_rows")) == 1.0
    assert float(mesher_el.attrib.pop("anchor_after")) == 2.5
    assert float(mesher_el.attrib.pop("split_undo_time")) == 0.5
    assert mesher_el.attrib.pop("split_against_mesh") == "true"
    assert mesher_el.attrib.pop("strips_to_mean_edge") == "true"
    assert mesher_el.attrib.pop("strips_by_lines") == "true"
    assert float(mesher_el.attrib.pop("rest_edge_ratio")) == 1.05
    assert float(mesher_el.attrib.pop("step_riser_angle")) == 45.0
    tree.write(str(tmp_path / "old.xml"))
    old = zora.load(tmp_path / "old.xml").find("mesher")
    assert old.parity_stops is False and old.split_stop == 0.0 and old.floor_rows == 0.0
    assert old.anchor_after == 0.0 and old.split_undo_time == 0.0
    assert old.split_against_mesh is False and old.strips_to_mean_edge is False
    assert old.strips_by_lines is False and old.rest_edge_ratio == 0.0
    assert old.step_riser_angle == 0.0
    new = zora.load(tmp_path / "new.xml").find("mesher")
    assert new.parity_stops is True and new.split_stop == 1.0 and new.floor_rows == 1.0
    assert new.anchor_after == 2.5 and new.split_undo_time == 0.5
    assert new.split_against_mesh is True and new.strips_to_mean_edge is True
    assert new.strips_by_lines is True and new.rest_edge_ratio == 1.05
    assert new.step_riser_angle == 45.0


def test_obj_export_is_the_closed_quad_mesh(tmp_path, capsys):
    state = tmp_path / "pavilion.xml"
    assert main(["run", "quadmesher", "--steps", "400", "--out", str(state), "--quiet"]) == 0
    out = tmp_path / "mesh.obj"
    assert main(["export", str(state), "--to", "obj", "-o", str(out)]) == 0
    capsys.readouterr()
    faces = [ln.split()[1:] for ln in out.read_text().splitlines() if ln.startswith("f ")]
    assert faces and all(len(f) == 4 for f in faces)
    edges = {}
    for f in faces:
        for k in range(4):
            e = tuple(sorted((f[k], f[(k + 1) % 4])))
            edges[e] = edges.get(e, 0) + 1
    assert set(edges.values()) == {2}  # closed and manifold
    tm = trimesh.load(out, force="mesh", process=False)
    assert len(tm.faces) == 2 * len(faces) and tm.is_watertight


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(colour=1), "unknown key 'colour'"),
        (lambda d: d.pop("radius"), "'radius' is required"),
        (lambda d: d.update(floor_z=10.0), "must cut the sphere"),
        (lambda d: d["openings"][0].reverse() or d["openings"][0].insert(1, d["openings"][0]
                                                                          .pop(2)),
         "in order"),
        (lambda d: d["openings"].append(d["openings"][0]), "overlaps"),
        (lambda d: d["openings"].append([[0, 3, -4], [1, 3, -4], [1, 3, -3],
                                         [0, 3, -3]]), "above the floor"),
    ],
)
def test_bad_scenes_are_rejected(tmp_path, capsys, change, message):
    data = json.loads(pavilion().to_json())
    change(data)
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(data))
    with pytest.raises(SceneError, match=message):
        read(path)
    assert main(["run", "quadmesher", "--scene", str(path), "--steps", "1"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


# five windows on a 2.7 m sphere (benchmarks/quality.py, seed 5, rounded): its quads
# deformed in the wait for the planes, and joins there left 24 irregular nodes
FIVE_HIGH_WINDOWS = {
    "radius": 2.6908, "centre": [0.0, 0.0, 1.1825], "floor_z": 0.0,
    "edge_length": 0.3509, "openings": [
        [[-2.0103, -1.7862, 1.2761], [-1.1072, -2.4506, 1.2761],
         [-1.0355, -2.2919, 2.1391], [-1.8801, -1.6705, 2.1391]],
        [[1.1409, -2.4354, 1.2683], [2.2982, -1.3968, 1.2683],
         [1.9245, -1.1697, 2.655], [0.9554, -2.0394, 2.655]],
        [[-2.1049, 1.6637, 1.3874], [-2.6758, 0.1959, 1.3874],
         [-2.3656, 0.1732, 2.453], [-1.8609, 1.4708, 2.453]],
        [[1.0002, 2.4708, 1.5499], [-0.1992, 2.6581, 1.5499],
         [-0.1662, 2.2179, 2.6969], [0.8345, 2.0616, 2.6969]],
        [[2.4622, 0.8977, 1.7924], [1.6661, 2.023, 1.7924],
         [1.2974, 1.5753, 2.9362], [1.9173, 0.699, 2.9362]],
    ]}


@pytest.mark.parametrize("scene", ["", "examples/scenes/lantern.json", "five-high"])
def test_the_sphere_grows_by_strips_with_no_node_but_the_cubes_corners_irregular(
        scene, tmp_path):
    """Until the planes switch on, the mesh refines by whole strips: its only nodes
    without four faces are the cube's eight corners (node splits, from the rhombic
    dodecahedron, left 26-53 on the shipped scenes), and it is as fine as the sphere
    asks for (the mean edge within 5 % of the target). No quad is joined before then,
    in the wait for the planes after full size either (joins there left one scene
    with 24)."""
    if scene == "five-high":
        scene = str(tmp_path / "five-high.json")
        (tmp_path / "five-high.json").write_text(json.dumps(FIVE_HIGH_WINDOWS))
    m = quadmesher(scene=scene)
    mesher = m.find("mesher")
    start = len(mesher.mesh.faces)
    while not mesher.planes_on():
        m.run(steps=25)
        valences = [mesher.mesh.valence(v) for v in mesher.mesh.nodes()]
        assert sorted(v for v in valences if v != 4) == [3] * 8, m.time
    metrics = m.metrics()
    assert len(mesher.mesh.faces) > 10 * start
    assert abs(metrics["edge_length_mean_m"] / mesher.edge_length - 1.0) < 0.05
    assert metrics["closed_manifold"] and metrics["euler_characteristic"] == 2


def test_a_turned_start_grows_another_mesh_of_the_same_kind(capsys):
    """``start_turn`` turns the start cube about the vertical through the centre: every
    node keeps its height and distance from the axis and turns by the angle. The mesh
    that grows from it is another one (the rules are chaotic), with the cube's eight
    corners still the only irregular nodes when the planes come on. A turn outside
    -180..180 degrees (or NaN) is refused in one line."""
    plain, turned = quadmesher(), quadmesher(start_turn=30.0)
    a, b = plain.find("nodes").positions, turned.find("nodes").positions
    centre = plain.find("mesher").scene().centre
    ra, rb = a - centre, b - centre
    np.testing.assert_allclose(rb[:, 2], ra[:, 2], atol=1e-12)
    np.testing.assert_allclose(np.hypot(rb[:, 0], rb[:, 1]), np.hypot(ra[:, 0], ra[:, 1]),
                               atol=1e-12)
    off_axis = np.hypot(ra[:, 0], ra[:, 1]) > 1e-6
    turn = np.degrees(np.arctan2(rb[:, 1], rb[:, 0]) - np.arctan2(ra[:, 1], ra[:, 0]))
    np.testing.assert_allclose((turn[off_axis] + 540) % 360 - 180, 30.0, atol=1e-9)
    mesher = turned.find("mesher")
    while mesher.full_size_at < 0:
        turned.run(steps=50)
    # to the step the planes come on, not past it: node splits may begin at once
    ahead = mesher.full_size_at + mesher.planes_after - turned.time
    turned.run(steps=max(int(ahead / turned.dt) - 2, 0))
    while not mesher.planes_on():
        turned.run(steps=1)
    assert sorted(mesher.mesh.valence(v) for v in mesher.mesh.nodes()
                  if mesher.mesh.valence(v) != 4) == [3] * 8
    plain.run(steps=turned.step_count)
    assert len(mesher.mesh.faces) != len(plain.find("mesher").mesh.faces) or not np.allclose(
        turned.find("nodes").positions, plain.find("nodes").positions)
    for bad in ("200", "nan"):
        assert main(["run", "quadmesher", "--set", f"start_turn={bad}", "--steps", "1"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [f"zora: error: quadmesher: start_turn must lie in -180..180 degrees, "
                       f"not {float(bad)}"]


def count_splits(monkeypatch) -> dict[int, int]:
    """Node id -> how many times the grammar split it, from now to the test's end."""
    from zora.apps.quadmesher.rules import GrammarRules

    splits: dict[int, int] = {}
    original = GrammarRules._split

    def counted(self, v, *args):
        splits[v] = splits.get(v, 0) + 1
        return original(self, v, *args)

    monkeypatch.setattr(GrammarRules, "_split", counted)
    return splits


def test_without_splits_along_a_chain_no_node_is_split_and_joined_again_and_again(
        monkeypatch):
    """A node stretched along an anchored chain next to it cannot be relieved by a
    split: the chain's node count holds the row beside it at its spacing, the split's
    quad never opens and is joined at the next check. On the built-in pavilion the same
    nodes were split every half second through the whole edit window (82 splits, 80
    joins), and the settled mesh kept what the cycle left: 16 nodes without four faces
    where the cube has 8. With ``split_beside_chains`` off no node is split twice and
    the cycle's nodes are gone. (With the corners chosen by colour, ``parity_stops``,
    the built-in's chains are others, and one node next to a chain is split and joined
    again 21 times though its stretch does not run along the chain: the rule is shown
    here on the chains of the nearest corners.)"""
    splits = count_splits(monkeypatch)
    model = quadmesher()
    model.find("mesher").split_beside_chains = False
    model.find("mesher").parity_stops = False
    assert model.run(until_stable=True, max_steps=8000).stable
    metrics = model.metrics()
    assert max(splits.values(), default=0) <= 1
    assert metrics["irregular_nodes"] <= 12
    assert metrics["closed_manifold"] and metrics["euler_characteristic"] == 2
    assert metrics["floor_alignment"] == 1.0 and metrics["opening_alignment_min"] == 1.0


@pytest.mark.slow
def test_a_split_a_join_undid_is_not_made_again(monkeypatch):
    """A node stretched where its quads cannot open splits, the next check joins the
    two halves and the node, still stretched, splits again: on the built-in pavilion
    (edges 80 N/m, diagonals 35) three nodes beside the chains went round that cycle
    13-14 times each, every half second to the end of the edit window, and the mesh
    settled with 12 nodes without four faces. A split undone within ``split_undo_time``
    (0.5 s) marks the kept node, which is not split again: no node is split more than
    twice, and 8 such nodes are left (the cube's eight corners' count). (With the splits
    judged against the mesh's mean edge, ``split_against_mesh``, one node still goes
    round the cycle 17 times without the memory, but the window closes with it joined:
    8 such nodes either way.) Shown with the strips cut by each family's width alone
    (``strips_to_mean_edge`` off), where it arose: with them cut to the mesh's mean edge
    as well the built-in makes 4 splits after the planes are on, none undone."""
    splits = count_splits(monkeypatch)
    found = []
    for undo in (0.0, 0.5):
        splits.clear()
        model = quadmesher()
        mesher = model.find("mesher")
        mesher.strips_to_mean_edge = False
        mesher.split_undo_time = undo
        assert model.run(until_stable=True, max_steps=8000).stable
        metrics = model.metrics()
        assert metrics["closed_manifold"] and metrics["euler_characteristic"] == 2
        assert metrics["floor_alignment"] == 1.0 and metrics["opening_alignment_min"] == 1.0
        found.append((max(splits.values()), metrics["irregular_nodes"], len(mesher.unsplit_nodes)))
    (cycled, _, marked0), (most, irregular, marked) = found
    assert cycled >= 10 and marked0 == 0
    assert most <= 2 and irregular <= 8 and marked > 0


def test_the_strips_follow_the_mesh_mean_edge_once_the_sphere_is_full_size():
    """The built-in at 0.43 m with the start turned 45 degrees: every family of strips
    stopped just short of its next cut (six strips at 1.06 times the target are nearer
    it than seven at 0.91), and the planes came on over a mesh 6 % coarse, 240 quads,
    that no node split can refine. Cut on while that brings the mesh's mean edge nearer
    the target (``strips_to_mean_edge``): 266 quads, mean edge 1.01 times the target,
    and still no node without four faces but the cube's eight corners."""
    found = []
    for on in (False, True):
        model = quadmesher(edge_length=0.43, start_turn=45.0)
        mesher = model.find("mesher")
        mesher.strips_to_mean_edge = on
        while not mesher.planes_on():
            model.run(steps=20)
            assert model.step_count < 3000
        metrics = mesher.metrics()
        found.append((metrics["faces"], metrics["edge_length_mean_m"] / 0.43,
                      metrics["irregular_nodes"]))
    (faces0, edge0, _), (faces, edge, irregular) = found
    assert faces0 == 240 and edge0 > 1.05
    assert faces > faces0 and abs(edge - 1.0) < 0.02 and irregular == 8


@pytest.mark.slow
def test_a_mesh_a_little_coarse_all_over_is_not_refined_node_by_node(monkeypatch):
    """The built-in at 0.43 m with the start turned 45 degrees: its strips stop one short
    (edges 6 % long as the planes come on) and a fifth of its nodes average over
    ``split_ratio`` target edges. Split node by node against the target, 255 splits were
    made, their 3-5 pairs could not open and were joined again, and the mesh settled
    with 18 nodes without four faces, CV 0.171 and 7.6 degrees. Split against the
    mesh's own mean edge (``split_against_mesh``): 10 splits, 8 such nodes, CV 0.139
    and 5.6 degrees. (Shown with the strips cut by each family's width alone: cut to
    the mesh's mean edge as well, ``strips_to_mean_edge``, this mesh is not coarse.)"""
    splits = count_splits(monkeypatch)
    found = []
    for against in (False, True):
        splits.clear()
        model = quadmesher(edge_length=0.43, start_turn=45.0)
        model.find("mesher").strips_to_mean_edge = False
        model.find("mesher").split_against_mesh = against
        assert model.run(until_stable=True, max_steps=8000).stable
        metrics = model.metrics()
        assert metrics["closed_manifold"] and metrics["euler_characteristic"] == 2
        assert metrics["floor_alignment"] == 1.0 and metrics["opening_alignment_min"] == 1.0
        found.append((sum(splits.values()), metrics["irregular_nodes"],
                      metrics["edge_length_cv"]))
    (splits0, irregular0, cv0), (splits, irregular, cv) = found
    assert splits0 > 100 and irregular0 >= 16 and cv0 > 0.16
    assert splits <= 20 and irregular <= 8 and cv < 0.145


def test_splits_made_while_the_sphere_grows_are_not_remembered(monkeypatch):
    """The paper's growth (node splits) joins 131 of its 644 splits again while the sphere
    grows; such a node may open later, the sphere grown round it, so none is marked
    (marked, they held that growth back: the pavilion at 0.15 m settled with 1,816 quads
    and CV 0.186, against 2,281 and 0.106 unmarked)."""
    from zora.apps.quadmesher.rules import GrammarRules
    from zora.apps.quadmesher.topology import QuadMesh

    made: set[frozenset[int]] = set()
    undone = []
    split, collapse = GrammarRules._split, QuadMesh.collapse

    def splitting(self, v, *args):
        before = set(self.mesh.nodes())
        split(self, v, *args)
        made.add(frozenset({v, *(set(self.mesh.nodes()) - before)}))

    def collapsing(self, fid, k):
        kept = collapse(self, fid, k)
        if kept is not None and frozenset(kept) in made:
            undone.append(kept)
        return kept

    monkeypatch.setattr(GrammarRules, "_split", splitting)
    monkeypatch.setattr(QuadMesh, "collapse", collapsing)
    model = quadmesher(growth="nodes")
    mesher = model.find("mesher")
    while not mesher.planes_on():
        model.run(steps=20)
        assert model.step_count < 3000
    assert len(undone) >= 50
    assert len(mesher.unsplit_nodes) == 0 and len(mesher.recent_splits) == 0


def test_the_memory_of_recent_splits_marks_a_node_whose_split_was_undone():
    """``UndoneSplits``: a collapse of a split's two nodes within the horizon marks the
    kept node; after it, or of two other nodes, it does not; a node that goes is
    forgotten."""
    from zora.apps.quadmesher.undone import UndoneSplits

    memory = UndoneSplits()
    memory.split(1, 2, now=10.0)
    memory.split(3, 4, now=10.0)
    memory.split(5, 6, now=10.0)
    memory.collapsed(2, 1, now=10.25, horizon=0.5)  # either way round
    memory.collapsed(3, 7, now=10.25, horizon=0.5)  # not a split pair
    assert memory.marked_nodes().tolist() == [2]
    memory.collapsed(4, 3, now=10.75, horizon=0.5)  # too late: the split had opened
    assert memory.marked_nodes().tolist() == [2]
    assert memory.pairs().tolist() == [[5, 6]]  # the collapses' removed nodes are gone
    memory.expire(now=10.6, horizon=0.5)
    assert memory.pairs().shape == (0, 2) and memory.times().shape == (0,)
    memory.forget(2)
    assert memory.marked_nodes().tolist() == []
    again = UndoneSplits.from_keys(np.array([[8, 9]]), np.array([1.5]), np.array([4]))
    assert again.recent == {(8, 9): 1.5} and again.marked_nodes().tolist() == [4]
    with pytest.raises(ValueError, match="1 recent splits but 0 split times"):
        UndoneSplits.from_keys(np.array([[8, 9]]), np.zeros(0), np.zeros(0, np.int64))


@pytest.mark.slow
def test_resume_is_exact_between_a_split_and_the_join_that_undoes_it(tmp_path):
    """Saved at step 1,630 of the built-in pavilion (its strips cut by each family's
    width alone, ``strips_to_mean_edge`` off, where the split-and-join cycle arises),
    0.02 s after three splits and with nodes marked by undone ones, the file holds them
    (node indices and times) and the loaded model goes on with the same bits."""
    straight = quadmesher()
    straight.find("mesher").strips_to_mean_edge = False
    straight.run(steps=2030)
    first = quadmesher()
    first.find("mesher").strips_to_mean_edge = False
    first.run(steps=1630)
    mesher = first.find("mesher")
    assert len(mesher.recent_splits) and len(mesher.unsplit_nodes)
    zora.save(first, tmp_path / "s.xml")
    resumed = zora.load(tmp_path / "s.xml")
    again = resumed.find("mesher")
    for key in ("recent_splits", "recent_split_times", "unsplit_nodes"):
        np.testing.assert_array_equal(again.get_property(key), mesher.get_property(key))
    resumed.run(steps=400)
    assert np.array_equal(straight.world.bodies.col("pos"), resumed.world.bodies.col("pos"))
    np.testing.assert_array_equal(resumed.find("mesher").unsplit_nodes,
                                  straight.find("mesher").unsplit_nodes)


def test_the_edit_window_closes_with_joins_and_leaves_fewer_irregular_nodes(monkeypatch):
    """Splits beside a chain that cannot open are joined at the next check; those
    standing when the window closed stayed as nodes without four faces. With no splits
    in the window's last ``split_stop`` seconds (1 s) the built-in pavilion at 0.4 m
    settled with 10 irregular nodes (14 with ``split_stop`` 0, measured when it came
    in), and no split is made in that last second. (Since the memory of undone splits,
    ``split_undo_time``, the built-in settles alike with ``split_stop`` 0: 8 such nodes
    with the strips cut by each family's width alone, 12 with them cut to the mesh's
    mean edge, ``strips_to_mean_edge``, where 4 splits are made, none in that second;
    with that cut only where it brings the lines' counts nearer, ``strips_by_lines``,
    the default, none is made: shown without it.)"""
    from zora.apps.quadmesher.rules import GrammarRules

    left: list[float] = []
    original = GrammarRules._split

    def timed(self, *args):
        left.append(self.edit_time_left())
        return original(self, *args)

    monkeypatch.setattr(GrammarRules, "_split", timed)
    model = quadmesher(edge_length=0.4)
    model.find("mesher").strips_by_lines = False
    assert model.run(until_stable=True, max_steps=8000).stable
    mesher = model.find("mesher")
    assert left and min(left) >= mesher.split_stop == 1.0
    metrics = model.metrics()
    assert metrics["irregular_nodes"] <= 12
    assert metrics["closed_manifold"] and metrics["euler_characteristic"] == 2
    assert metrics["floor_alignment"] == 1.0 and metrics["opening_alignment_min"] == 1.0


# five windows on a 2 m sphere (generated by benchmarks/quality.py, seed 1, rounded, before
# the note for openings under an edge above the floor, which two of these get)
FIVE_WINDOWS = {
    "radius": 2.0198, "centre": [0.0, 0.0, 0.639], "floor_z": 0.0,
    "edge_length": 0.3825, "openings": [
        [[1.2995, -1.5254, 0.8924], [1.961, -0.4125, 0.8924],
         [1.7015, -0.358, 1.6669], [1.1276, -1.3236, 1.6669]],
        [[1.8212, 0.8041, 0.2978], [0.9962, 1.7236, 0.2978],
         [0.9395, 1.6254, 1.3842], [1.7174, 0.7583, 1.3842]],
        [[-1.9654, 0.3836, 0.3746], [-1.764, -0.9476, 0.3746],
         [-1.656, -0.8896, 1.3778], [-1.845, 0.3601, 1.3778]],
        [[-1.4448, -1.4114, 0.6241], [-0.5113, -1.954, 0.6241],
         [-0.4553, -1.7403, 1.5576], [-1.2868, -1.257, 1.5576]],
        [[-0.3661, 1.9864, 0.6326], [-1.5323, 1.316, 0.6326],
         [-1.3047, 1.1205, 1.6983], [-0.3117, 1.6913, 1.6983]],
    ]}


def test_every_line_is_held_by_one_unbroken_chain(tmp_path):
    """The floor's chain is found stretch by stretch between six stops. Where part of
    the floor had no chain, the way round the whole floor along the chain cost less
    than the short way over nodes off the plane, so a stretch went back over the
    others: this scene settled with 10 % of its floor followed by no edge and its chain
    broken in two places. A stretch may not run back over the line's others now."""
    path = tmp_path / "five.json"
    path.write_text(json.dumps(FIVE_WINDOWS))
    m = quadmesher(scene=str(path))
    assert m.run(until_stable=True, max_steps=8000).stable
    mesher = m.find("mesher")
    mesh = mesher.mesh
    for k, (name, _, _, arc) in enumerate(mesher.planes()):
        chain = mesher.anchor_nodes[mesher.anchor_planes == k]
        keys = mesher.nodes.keys[chain].tolist()
        if arc is None:
            keys.append(keys[0])  # the floor line is closed
        assert all(mesh.has_edge(a, b) for a, b in itertools.pairwise(keys)), name
    metrics = m.metrics()
    assert metrics["floor_alignment"] == 1.0 and metrics["opening_alignment_min"] == 1.0


# six windows round a 2 m sphere at about its middle (benchmarks/quality.py, seed 1,
# exact: rounded, its mesh grows otherwise), their sills 1.4-2.3 edges above the floor
SIX_WINDOWS = {
    "radius": 2.019834145469937, "centre": [0.0, 0.0, 0.6390181591562594],
    "floor_z": 0.0, "edge_length": 0.3824680369998581, "openings": [
        [[1.2995240893969493, -1.5253792079212327, 0.8923665128609788],
         [1.960955797981269, -0.4125493246207321, 0.8923665128609788],
         [1.701509982093126, -0.35796665823400586, 1.6668574596485584],
         [1.1275895215770235, -1.323562699081336, 1.6668574596485584]],
        [[-1.4447855546415973, -1.411418183395864, 0.6240719929333791],
         [-0.511271761861156, -1.9539978947902932, 0.6240719929333791],
         [-0.45534819513627633, -1.7402670772466193, 1.5576358686763372],
         [-1.2867530416117001, -1.257035436598903, 1.5576358686763372]],
        [[1.3048788843097143, 1.5392377722823694, 0.5508810337883755],
         [0.4615589275873838, 1.9644147165765533, 0.5508810337883755],
         [0.4196105425010428, 1.7858805791675703, 1.4841734849871704],
         [1.1862860922340028, 1.3993454747838703, 1.4841734849871704]],
        [[-0.3661309390274141, 1.9863627452510957, 0.6326029450751824],
         [-1.5322535026252098, 1.3160121670894007, 0.6326029450751824],
         [-1.3046528840534901, 1.1205319918022953, 1.6982720865432488],
         [-0.3117459250214993, 1.6913088336415674, 1.6982720865432488]],
        [[-1.870252306797724, 0.761311526763945, 0.5911533146415933],
         [-2.002476264448898, -0.2598610055099515, 0.5911533146415933],
         [-1.8410424489250334, -0.23891176662502286, 1.4347655086526283],
         [-1.7194780023833052, 0.6999368045014436, 1.4347655086526283]],
        [[2.0138290919393564, 0.05685230986592947, 0.7838980353568054],
         [1.7278702499258543, 1.0359556921507556, 0.7838980353568054],
         [1.4410999162722078, 0.8640206990566766, 1.7599237029591785],
         [1.6795988795483214, 0.047416673208644185, 1.7599237029591785]],
    ]}


def floor_rungs(model) -> int:
    """Edges longer than 1.4 edge lengths between a node of the floor's chain and a node
    of an opening's (both ends anchored: no split can reach them)."""
    mesher = model.find("mesher")
    on = {}
    for node, plane in zip(mesher._anchor_nodes.tolist(), mesher._anchor_planes.tolist(),
                           strict=True):
        on.setdefault(node, set()).add(plane)
    edges = mesher.mesh.edges()
    pos = model.world.bodies.col("pos")[mesher.nodes.rows_of(edges)]
    length = np.linalg.norm(pos[:, 1] - pos[:, 0], axis=1) / mesher.edge_length
    return sum(1 for (a, b), x in zip(edges.tolist(), length, strict=True)
               if a in on and b in on and (0 in on[a]) != (0 in on[b]) and x > 1.4)


def test_a_window_near_the_floor_gets_the_rows_its_height_rounds_to(tmp_path):
    """Sills 1.4-2.3 edges above the floor: with each window's corners chosen by their
    distance from their marks and the sides' counts alone, the rows between the floor's
    chain and the windows' were one edge, stretched to 1.5-1.7 edges once both chains
    were on their lines, where no split can reach (13 such edges at the grammar's first
    check). ``floor_rows`` chooses the corners so the rows round the sill's height:
    3 such edges are left (the mesh then settles to CV 0.141 and 5.6 degrees, against
    0.165 and 6.2). Shown with the edges and diagonals at 60 and 30 N/m and the strips
    cut by each family's width alone, as they were then: at 80 and 35 the rows near
    this floor come out right either way."""
    path = tmp_path / "six.json"
    path.write_text(json.dumps(SIX_WINDOWS))
    counts = []
    for weight in (0.0, 1.0):
        model = quadmesher(scene=str(path))
        model.find("edges").stiffness, model.find("diagonals").stiffness = 60.0, 30.0
        mesher = model.find("mesher")
        mesher.floor_rows = weight
        mesher.strips_to_mean_edge = False
        # the chains chosen as the planes switch on, as they were when this was measured
        # (later, with anchor_after, the planes have drawn the rows: 5 such edges either way)
        mesher.anchor_after = 0.0
        while not (len(mesher.anchor_nodes) and model.time >= mesher.last_check):
            model.run(steps=20)
            assert model.step_count < 4000
        counts.append(floor_rungs(model))
    assert counts[0] >= 10 and counts[1] <= 4


def test_a_corner_near_the_floor_takes_the_node_whose_rows_round_its_height():
    """``row_cost``: n rows spanning a gap of g edge lengths cost (n - g)^2 / n, the sum
    of their squared relative errors: one row over 1.6 costs 0.36, two 0.08. Added to
    a node's cost (``extra``), it turns the choice to another node of the colour."""
    from zora.apps.quadmesher.stops import choose_stops, row_cost

    assert row_cost(np.array([1.0, 2.0]), 1.6) == pytest.approx([0.36, 0.08])
    marks = np.array([[0.0, 0.0, 0.0], [1.7, 0.0, 0.0]])
    ids, colour = np.array([10, 11, 12]), np.array([0, 1, 0])
    pos = np.array([[0.0, 0.0, 0.0], [1.7, 0.0, 0.0], [1.7, 0.3, 0.0]])
    assert choose_stops(marks, np.array([1.7]), False, pos, ids, colour, 1.0) == [10, 12]
    extra = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]])  # node 12: 0.09 + 0.5 now
    assert choose_stops(marks, np.array([1.7]), False, pos, ids, colour, 1.0,
                        extra=extra) == [10, 11]


def test_the_chains_are_chosen_once_the_planes_have_drawn_the_rows():
    """Chosen as the planes switch on, the built-in pavilion's chains lay 0.29 edge
    lengths from their lines on average (up to 0.51) and the snap onto them sheared the
    quads beside them; chosen ``anchor_after`` (2.5 s) later, once the planes have
    drawn the rows onto the lines, 0.08 (up to 0.38). With the stiffer edges (80 N/m)
    and diagonals (35 N/m), 0.20 at once and 0.10 later; with the strips cut to the
    mesh's mean edge too (``strips_to_mean_edge``), over more quads, 0.29 and 0.08;
    with that strip one that brings the lines' counts nearer (``strips_by_lines``),
    0.18 and 0.07."""
    from zora.physics.numerics import dot

    found = []
    for after in (0.0, 2.5):
        model = quadmesher()
        mesher = model.find("mesher")
        mesher.anchor_after = after
        model.run(steps=1100)  # growing: the planes switch on after step 1,200
        assert not len(mesher.anchor_nodes)
        while not len(mesher.anchor_nodes):
            model.run(steps=1)
            assert model.step_count < 3000
        on_for = model.time - mesher.full_size_at - mesher.planes_after
        assert after <= on_for < after + 0.05
        planes = mesher.planes()
        rows = mesher.nodes.rows_of(mesher._anchor_nodes)
        points = np.array([planes[k][1] for k in mesher._anchor_planes])
        normals = np.array([planes[k][2] for k in mesher._anchor_planes])
        off = np.abs(dot(model.world.bodies.col("pos")[rows] - points, normals))
        found.append(off.mean() / mesher.edge_length)
    assert found[0] == pytest.approx(0.18, abs=0.02)
    assert found[1] < 0.6 * found[0]


def test_a_degenerate_mesh_stops_the_run_instead_of_settling():
    """A mesh collapsed below its 12 start faces is never reported as settled."""
    from zora.core.errors import ModelDegenerate

    m = quadmesher(growth="nodes")  # the 12 faces of the rhombic dodecahedron
    mesher = m.find("mesher")
    mesh = mesher.mesh
    for fid in sorted(mesh.faces):  # collapse a quad by hand, as the join rule does
        kept = mesh.collapse(fid, 0)
        if kept is not None:
            mesher._drop_node(kept[1])
            mesher.rebuild_springs()
            break
    assert len(mesh.faces) < 12
    with pytest.raises(ModelDegenerate, match="collapsed to"):
        m.run(until_stable=True, max_steps=100)


def test_quads_folded_onto_one_another_stop_the_run_as_degenerate():
    """Two quads on the same four nodes (folded onto one another; a collapsing mesh made
    them, and so can a faces array set by hand) share a diagonal. That was an internal
    error ("a pair is listed twice"); it is the degenerate mesh it is, with a hint."""
    from zora.core.errors import ModelDegenerate

    m = quadmesher()
    m.step()
    mesher = m.find("mesher")
    faces = mesher.faces
    mesher.faces = np.vstack([faces, faces[0][[0, 3, 2, 1]]])  # face 0 turned over
    with pytest.raises(ModelDegenerate, match=r"share the diagonal.*shape\.field_stiffness"):
        mesher.rebuild_springs()


def test_a_mesh_far_too_coarse_for_its_sphere_stops_the_run():
    """Full size with the planes on but a third of the faces the sphere needs."""
    from zora.core.errors import ModelDegenerate

    m = quadmesher(start_radius=2.0, start_edges=10.0)  # full size at once: 12 faces
    m.find("mesher").planes_after = 0.0
    with pytest.raises(ModelDegenerate, match="where the sphere needs about 314"):
        m.run(steps=50)


@pytest.mark.parametrize(("edge", "checks", "faces"), [(0.12, 7, 150), (0.08, 9, 1500)])
def test_the_start_is_made_at_the_targets_scale_and_a_fine_mesh_grows(edge, checks, faces):
    """0.12 m collapsed to 2 faces from the 1 m start; the start is now at most
    start_edges target edges in radius, and the edges' pull is capped: the face count
    only rises while the sphere grows, the mesh stays closed and on the sphere."""
    m = quadmesher(edge_length=edge)
    mesher = m.find("mesher")
    assert mesher.radius == pytest.approx(2.5 * edge)
    counts = []
    for _ in range(checks):  # the old start had collapsed to 2 faces by step 600
        m.run(steps=100)
        counts.append(len(mesher.mesh.faces))
    assert counts == sorted(counts) and counts[-1] > faces, counts
    assert not mesher.mesh.problems() and mesher.mesh.euler() == 2
    pos, _ = mesher.mesh_geometry()
    off = np.linalg.norm(pos - mesher.scene().centre, axis=1) / mesher.radius - 1.0
    assert np.abs(off).mean() < 0.05, np.abs(off).mean()


def test_six_openings_grow_with_a_field_that_pulls_as_the_sphere_grows(tmp_path):
    """Six windows on a 3 m sphere at 0.4 m edges (the same sphere without them grows
    well). The field's bands are two edge lengths wide in metres; at full pull from the
    first step, on the small starting sphere (1 m), the 24 sides' bands lay over one
    another, their crossing directions sheared and folded the young mesh, and it
    collapsed to 9 faces by step 352. The pull now grows with the sphere, and the mesh
    grows, closed, to a settled mesh. With shape.field_reach=angle (each band keeps its
    angle on the full sphere) it grows even at three times the field's pull."""
    centre = np.array([0.0, 0.0, 1.2])
    openings = [(60 * k + 10, 18 + 8 * (k % 2), 30, 28) for k in range(6)]
    path = tmp_path / "six.json"
    path.write_text(json.dumps(windows_spec(3.0, centre, 0.4, openings)))
    strong = quadmesher(scene=str(path))
    strong.find("shape").set_properties(field_reach="angle", field_stiffness=240.0)
    strong.run(steps=600)
    assert len(strong.find("mesher").mesh.faces) > 150  # it grew past the collapse
    m = quadmesher(scene=str(path))
    assert m.run(until_stable=True, max_steps=8000).stable
    metrics = m.metrics()
    assert_mesh_topology(metrics, m.find("mesher").edge_length)
    assert metrics["folded_quads"] == 0
    assert min(metrics["floor_alignment"], metrics["opening_alignment_min"]) >= 0.95


def test_cli_exit_1_and_nothing_written_for_a_degenerate_mesh(tmp_path, capsys):
    out = tmp_path / "pavilion.xml"
    out.write_text("the user's earlier file")
    code = main(["run", "quadmesher", "--set", "start_radius=2", "--set", "start_edges=10", "--set",
                 "mesher.planes_after=0", "--until-stable", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    errors = [ln for ln in err.splitlines() if not ln.startswith("zora run: note:")]
    assert len(errors) == 1 and "faces" in errors[0] and "was not written" in errors[0]
    assert out.read_text() == "the user's earlier file"


def test_magnetic_planes_pull_nodes_on_and_push_face_centres_off():
    """k d (1 - (d / reach)^2)^2 along the normal: towards the plane for a node, away
    from it for a quad's centre (shared by its corners), nothing beyond the reach or
    outside the plane's arc."""
    k, reach = 50.0, 0.25
    normal = np.array([0.0, 0.0, 1.0])
    # a quad whose centre is 0.1 m above the plane z = 0, and two lone nodes
    pos = np.array([[0, 0, 0.1], [1, 0, 0.1], [1, 1, 0.1], [0, 1, 0.1],
                    [3, 0, -0.2], [3, 0, 0.3], [-3, 0, 0.05]], dtype=float)
    rows = np.array([[0, 1, 2, 3]])
    nodes = np.array([4, 5, 6])
    centre = np.array([0.0, 0.0, 0.0])
    # one plane without an arc, and the same plane acting only where x > 0
    arcs = np.zeros((2, 3, 2))
    arcs[1, :, 0] = [1, 0, 0]
    arcs[1, :, 1] = [1, 0, 0]
    for has_arc in ([False], [True]):
        force = np.zeros((7, 3))
        plane = 1 if has_arc[0] else 0
        plane_forces(pos, rows, nodes, centre, np.zeros((1, 3)), normal[None],
                     arcs[plane:plane + 1], np.array(has_arc), k, reach, force)

        def law(d):
            return k * d * (1 - (d / reach) ** 2) ** 2

        np.testing.assert_allclose(force[4], [0, 0, law(0.2)])  # pulled up onto it
        np.testing.assert_allclose(force[5], 0.0)  # beyond the reach
        np.testing.assert_allclose(force[6], [0, 0, 0 if has_arc[0] else -law(0.05)])
        np.testing.assert_allclose(force[:4], [[0, 0, law(0.1)]] * 4)  # the centre pushed


def test_a_folded_quad_is_counted_and_its_frame_refused():
    """A dart (one corner pushed in past the diagonal) cannot be framed with true mitres:
    its boards would cross (a settled mesh gave boards with a 98-degree mitre and a
    negative volume). The metric counts it and the board maker refuses it by name."""
    from zora.apps.quadmesher.boards import all_boards, folded_corners

    centre = np.zeros(3)

    def on_sphere(yz):  # (y, z) offsets seen from +x, on the 2 m sphere
        yz = np.asarray(yz, dtype=float)
        return np.column_stack([np.sqrt(4.0 - (yz ** 2).sum(axis=1)), yz])

    square = on_sphere([[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]])
    dart = on_sphere([[-0.2, -0.2], [0.2, -0.2], [-0.1, -0.1], [-0.2, 0.2]])
    folded = folded_corners(np.stack([square, dart]), centre)
    assert folded.tolist() == [[False] * 4, [False, False, True, False]]
    positions = np.vstack([square, dart])
    assert len(all_boards(positions, np.array([[0, 1, 2, 3]]), centre, 0.12, 0.02)) == 4
    with pytest.raises(ValueError, match="frame F2: its quad is folded"):
        all_boards(positions, np.array([[0, 1, 2, 3], [4, 5, 6, 7]]), centre, 0.12, 0.02)


def test_frames_of_a_folded_mesh_are_refused_and_nothing_is_written(pavilion_state, tmp_path,
                                                                    capsys):
    """The settled pavilion with one frame's corner pushed in past its diagonal: every
    board format exits 2 with the frame's id, and a file already there is left as it was."""
    from zora.apps.quadmesher.frames import kept_faces

    model = zora.load(pavilion_state)
    mesher = model.find("mesher")
    pos, faces = kept_faces(mesher)
    quad = faces[0]
    pos[quad[0]] = pos[quad[2]] + 0.3 * (pos[quad[0]] - pos[quad[2]])  # a dart
    mesher.nodes.positions = pos
    assert model.metrics()["folded_quads"] >= 1
    folded = tmp_path / "folded.xml"
    zora.save(model, folded)
    for fmt in ("frames-obj", "frames-dxf", "frames-3dm", "cutlist", "sheets-dxf"):
        out = tmp_path / f"out-{fmt}"
        out.write_text("kept")
        assert main(["export", str(folded), "--to", fmt, "-o", str(out)]) == 2, fmt
        err = capsys.readouterr().err.strip()
        assert "its quad is folded" in err and len(err.splitlines()) == 1, err
        assert out.read_text() == "kept"


def test_the_peer_benchmark_measures_a_mesh_as_the_mesher_does(settled):
    """``benchmarks/peers.py`` judges another remesher's quads by the QuadMesher's own
    measures: on the settled pavilion's quads it gives the figures ``metrics`` gives,
    and a broken mesh (a quad gone) is not called closed."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "peers", Path(__file__).resolve().parents[1] / "benchmarks" / "peers.py")
    peers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(peers)
    path, _ = settled_pavilion(settled)
    mesher = zora.load(path).find("mesher")
    m = mesher.model.metrics()
    pos, faces = mesher.mesh_geometry()
    row = peers.quad_figures(mesher.scene(), mesher.edge_length, pos, faces)
    assert row["closed"] and row["faces"] == m["faces"]
    assert row["cv"] == pytest.approx(m["edge_length_cv"], rel=1e-12)
    assert row["dev"] == pytest.approx(m["angle_deviation_mean_deg"], rel=1e-12)
    assert row["edge"] == pytest.approx(m["edge_length_mean_m"] / mesher.edge_length - 1)
    assert (row["floor"], row["opening"]) == (m["floor_alignment"],
                                             m["opening_alignment_min"])
    assert not peers.quad_figures(mesher.scene(), mesher.edge_length, pos,
                                  faces[1:])["closed"]


# five windows on a 2.7 m sphere (benchmarks/quality.py, seed 1, its fourth scene), kept
# exact: a rounded copy grows another mesh
CLOSE_WINDOWS = json.loads("""{"radius": 2.736408042482597, "centre": [0.0, 0.0,
1.196785024486721], "floor_z": 0.0, "edge_length": 0.47252523017846854, "openings":
[[[-0.3362932734601364, -2.7039934792707427, 0.9452794117258765], [1.2723683035040754,
-2.4095129802413164, 0.9452794117258765], [1.1172351298913514, -2.1157337384475188,
2.5247102435766293], [-0.2952908037877885, -2.3743097794236583, 2.5247102435766293]],
[[0.6435855325690528, 2.653743953313292, 1.019670181843912], [-0.6515123429500846,
2.6518090003736585, 1.019670181843912], [-0.6069621369513487, 2.4704791475868175,
2.2048816074635713], [0.5995773593333322, 2.4722817890622224, 2.2048816074635713]],
[[-2.245551957491233, 1.516336291034356, 1.5790802424307913], [-2.7095569790610186,
-0.008962060157299629, 1.5790802424307913], [-2.0003805196095583, -0.006616406553828529,
3.0639655125205763], [-1.657820236389063, 1.1194632927827528, 3.0639655125205763]],
[[1.8317231593098313, -1.8613369971146692, 2.014185676421618], [2.552000356463928,
-0.5541473899494864, 2.014185676421618], [1.9773061893515307, -0.4293569400116984,
3.039023289907173], [1.4192308127653914, -1.4421758035972476, 3.039023289907173]],
[[2.694526389751559, 0.36023678557380473, 1.509332570014311], [1.917724095217804,
1.9268049463734445, 1.509332570014311], [1.4825814559187809, 1.4896018096604289,
2.9492026830902747], [2.083122837060526, 0.27849698471398476, 2.9492026830902747]]]}""")


@pytest.mark.slow
def test_two_windows_an_edge_apart_keep_every_side_with_stiffer_edges(tmp_path):
    """Two windows about an edge length apart, the edges stiffer (75 N/m) and 1.12 times
    the scene's: the corner chosen for one window lay on the other's side chain, the node
    settled 0.7 edge lengths off both planes and that side was followed nowhere. Now
    every side is followed and no corner is on another opening's chain."""
    path = tmp_path / "close.json"
    path.write_text(json.dumps(CLOSE_WINDOWS))
    m = quadmesher(scene=str(path), edge_length=CLOSE_WINDOWS["edge_length"] * 1.12)
    m.find("edges").stiffness = 75.0
    assert m.run(until_stable=True, max_steps=20000).stable
    mesher = m.find("mesher")
    nodes, planes = mesher._anchor_nodes, mesher._anchor_planes
    for k in range(1, len(mesher.planes())):
        others = nodes[((planes - 1) // 4 != (k - 1) // 4) & (planes > 0)]
        assert nodes[planes == k][0] not in others
    assert m.metrics()["opening_alignment_min"] == 1.0


@pytest.mark.slow
def test_the_floors_chain_does_not_take_a_node_a_sills_chain_held_before_an_edit():
    """The lantern at 0.52 m with its edges at 70 N/m and diagonals at 35: after an edit
    the floor's chain, chosen first, ran through a node of the lowest window's sill chain
    (nothing chosen before it held one then), the node settled between the two lines and
    the sill was followed over 55 % of it. A node another line's chain held before the
    edit now costs a chain as one held by a chain chosen before it."""
    m = quadmesher(scene="examples/scenes/lantern.json", edge_length=0.52)
    m.find("edges").stiffness = 70.0
    m.find("diagonals").stiffness = 35.0
    assert m.run(until_stable=True, max_steps=20000).stable
    mesher = m.find("mesher")
    nodes, planes = mesher._anchor_nodes, mesher._anchor_planes
    floor = set(nodes[planes == 0].tolist())
    assert not floor & set(nodes[planes > 0].tolist())
    metrics = m.metrics()
    assert metrics["floor_alignment"] == metrics["opening_alignment_min"] == 1.0


def test_a_corner_is_not_taken_on_a_node_of_a_chain_chosen_before():
    """A node on a chain chosen before (the floor's, another opening's) cannot lie on an
    opening's two planes as well: it costs a corner ``stops.TAKEN_COST``, and the corners
    move off the nodes they took with none taken."""
    model = quadmesher()
    mesher = model.find("mesher")
    ids = np.array(sorted(mesher.mesh.nodes()), dtype=np.int64)
    pos = model.world.bodies.col("pos")[mesher.nodes.rows_of(ids)]
    colour = mesher.mesh.colours(ids)
    free = mesher._corner_stops(ids, pos, 1, colour, None, np.zeros(len(ids), dtype=bool))
    corners = {side[0] for side in free}
    taken = np.isin(ids, list(corners))
    guarded = mesher._corner_stops(ids, pos, 1, colour, None, taken)
    assert not {side[0] for side in guarded} & corners


def test_a_strip_crosses_a_line_once_for_each_chain_edge_it_will_give():
    """``strip_crossings`` on a cube of 4 x 4 quads a side, on the unit sphere: the
    equator (a closed line, like the floor) is crossed twice by each of the 8 strips
    that run round the vertical axes' way and never by the 4 that run beside it: 16
    crossings, the equator ring's 16 edges; the arc between two of the cube's side
    centres is a quarter of it, 4. ``count_cost`` is (n - l)^2 / n summed."""
    from zora.apps.quadmesher.crossings import count_cost, strip_crossings

    points, faces = cube(1.0, cuts=4)
    mesh = QuadMesh(faces)
    strips = mesh.strips()
    assert len(strips) == 12
    centre = np.zeros(3)
    up = np.array([0.0, 0.0, 1.0])
    arc = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    planes = [("equator", centre, up, None), ("quarter", centre, up, arc)]
    cents = [points[np.array([f for _, f in st])].mean(axis=1) for st in strips]
    def within_arc(points: np.ndarray, plane: int) -> np.ndarray:  # +x to +y
        return (points[:, 0] > 0) & (points[:, 1] > 0) if plane else np.ones(len(points), bool)

    x = strip_crossings(cents, planes, within_arc)
    assert sorted(x[:, 0].tolist()) == [0] * 4 + [2] * 8
    assert x.sum(axis=0).tolist() == [16, 4]
    assert count_cost(np.array([2, 0]), np.array([1.6, 0.5])) == pytest.approx(0.08 + 0.25)
    # the lines' lengths the counts are judged by: the floor's circle all round and each
    # opening side's arc (the built-in: radius 2 m, centre 1 m above the floor)
    mesher = quadmesher().find("mesher")
    sc = mesher.scene()
    lengths = mesher._plane_cache().lengths
    floor = 2 * np.pi * np.sqrt(sc.radius**2 - (sc.centre[2] - sc.floor_z) ** 2)
    assert lengths[0] == pytest.approx(floor, rel=1e-4) and (lengths[1:] > 0).all()
    # a strip that runs beside the equator and wanders over it at every face crosses it
    # at a slant of a few degrees: the rows beside the line, not its chain's edges
    turn = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    beside = np.stack([np.cos(turn), np.sin(turn), 0.01 * (-1.0) ** np.arange(24)], axis=1)
    across = np.stack([np.cos(turn), np.zeros(24), np.sin(turn)], axis=1)
    assert strip_crossings([beside, across], planes[:1], within_arc).ravel().tolist() == [0, 2]


@pytest.mark.slow
def test_the_strip_cut_to_the_mean_edge_is_one_that_brings_a_lines_chain_nearer():
    """The built-in at 0.35 m: its strips end 3 % coarse, and cut on to the mesh's mean
    edge (the widest strip each check) four strips that cross no line were cut; the
    field between the lines grew finer and the chains kept their counts, CV 0.116
    and 7.2 degrees against 0.102 and 5.4 uncut (0.125 and 6.7 against 0.104 and 5.1
    before flattened chain steps were turned straight). Only a strip that brings the
    lines' counts nearer their lengths (``strips_by_lines``): none is cut here, and the
    mesh is the uncut one."""
    found = []
    for by_lines in (False, True):
        model = quadmesher(edge_length=0.35)
        model.find("mesher").strips_by_lines = by_lines
        assert model.run(until_stable=True, max_steps=8000).stable
        metrics = model.metrics()
        assert metrics["floor_alignment"] == 1.0 and metrics["opening_alignment_min"] == 1.0
        found.append((metrics["faces"], metrics["edge_length_cv"]))
    uncut = quadmesher(edge_length=0.35)
    uncut.find("mesher").strips_to_mean_edge = False
    assert uncut.run(until_stable=True, max_steps=8000).stable
    (faces0, cv0), (faces, cv) = found
    assert faces0 > faces == uncut.metrics()["faces"]
    assert cv0 > cv + 0.01 and cv == pytest.approx(uncut.metrics()["edge_length_cv"],
                                                   abs=1e-9)
    assert cv < 0.11


def test_the_start_turn_keeps_the_cube_corners_off_an_opening():
    """``corner_turn``: the cube's upper corners lie at azimuth 45 + 90k degrees; an
    opening centred on one (azimuth 45, elevation 40) is farthest from all four at a turn
    of 45 (the corners then at 0 and 90 on either side of it); a scene without openings
    keeps 0. A direction inside an opening is 0 from it, one across the sphere pi - its
    angle from the nearest corner."""
    from zora.apps.quadmesher.startturn import corner_turn, opening_gaps, upper_corners

    def direction(az: float, el: float) -> np.ndarray:
        a, e = np.radians(az), np.radians(el)
        return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])

    centre = np.array([0.0, 0.0, 1.0])
    corners = np.array([centre + 2.0 * direction(45 + da, 40 + de)
                        for da, de in ((-8, -6), (8, -6), (8, 6), (-8, 6))])
    scene = SimpleNamespace(centre=centre, openings=[corners])
    assert corner_turn(scene) == 45.0
    assert corner_turn(SimpleNamespace(centre=centre, openings=[])) == 0.0
    assert opening_gaps(direction(45, 40)[None], corners, centre)[0] == 0.0
    far = opening_gaps(-direction(45, 40)[None], corners, centre)[0]
    nearest = min(np.arccos(np.clip(-direction(45, 40) @ ((c - centre) / 2.0), -1, 1))
                  for c in corners)
    assert far == pytest.approx(nearest)
    np.testing.assert_allclose(np.linalg.norm(upper_corners(10.0), axis=1), 1.0)


def test_the_start_turns_only_when_a_corner_would_land_on_an_opening(capsys):
    """``landings``: an upper corner (azimuth 45, elevation 40 at turn 0) inside an
    opening, half and one edge length (0.2 rad on a 2 m sphere with 0.4 m edges) below
    the middle of a wide window's lower side, and right at a window's corner; one
    corner at a window's corner and the next inside another window. "auto" turns the
    start only for the first two (to ``corner_turn``, whatever ``start_turn`` was),
    "always" by ``corner_turn`` on top of ``start_turn``, "off" never; anything else is
    refused in one line, also from ``--set``."""
    from zora.apps.quadmesher.startturn import (
        CLEAR_EDGES,
        added_turn,
        corner_turn,
        landings,
        lands_badly,
    )

    def landing(sc: SimpleNamespace, turn: float) -> tuple[float, str]:
        return min(landings(sc, turn))  # the corner nearest the one window

    def direction(az: float, el: float) -> np.ndarray:
        a, e = np.radians(az), np.radians(el)
        return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])

    centre = np.array([0.0, 0.0, 1.0])

    def scene(az: float, el: float, width: float, height: float) -> SimpleNamespace:
        """One window from (az, el) (its lower left corner) ``width`` by ``height``
        degrees."""
        corners = [centre + 2.0 * direction(az + da, el + de)
                   for da, de in ((0, 0), (width, 0), (width, height), (0, height))]
        return SimpleNamespace(centre=centre, radius=2.0, edge_length=0.4,
                               openings=[np.array(corners)])

    def above(gap: float) -> SimpleNamespace:
        """A window 40 degrees wide over azimuth 45 whose lower side (a great circle,
        highest in its middle) passes ``gap`` radians above elevation 40."""
        el = np.arctan(np.tan(np.radians(40.0) + gap) * np.cos(np.radians(20.0)))
        return scene(25, np.degrees(el), 40, 15)

    inside = scene(35, 30, 20, 20)
    at_corner = scene(45.5, 40.5, 20, 15)
    gap, kind = landing(inside, 0.0)
    assert (gap, kind) == (0.0, "inside") and lands_badly(inside, 0.0)
    gap, kind = landing(above(0.2), 0.0)
    assert kind == "side" and gap == pytest.approx(CLEAR_EDGES, abs=1e-9)
    gap, kind = landing(above(0.1), 0.0)
    assert kind == "side" and gap == pytest.approx(0.5, abs=1e-9)
    assert lands_badly(above(0.1), 0.0) and not lands_badly(above(0.21), 0.0)
    gap, kind = landing(at_corner, 0.0)
    assert kind == "corner" and gap < 0.2 and not lands_badly(at_corner, 0.0)
    both = SimpleNamespace(**{**vars(at_corner), "openings": at_corner.openings +
                              scene(125, 30, 20, 20).openings})  # the next corner inside
    assert [kind for _, kind in landings(both, 0.0)][:2] == ["corner", "inside"]
    assert lands_badly(both, 0.0)  # any corner, not only the nearest
    assert landing(SimpleNamespace(centre=centre, radius=2.0, edge_length=0.4,
                                   openings=[]), 0.0) == (math.inf, "clear")
    best = corner_turn(inside)
    assert 0 < best < 90 and not lands_badly(inside, best)
    assert added_turn(inside, 0.0, "auto") == best
    assert added_turn(inside, 10.0, "auto") == best - 10.0
    assert added_turn(inside, 10.0, "always") == best
    assert added_turn(inside, 0.0, "off") == 0.0
    assert added_turn(at_corner, 0.0, "auto") == 0.0
    with pytest.raises(ValueError, match="place_corners must be one of auto, always, off"):
        added_turn(inside, 0.0, "true")
    capsys.readouterr()
    assert main(["run", "quadmesher", "--set", "place_corners=true", "--steps", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["zora: error: quadmesher: place_corners must be one of auto, always, "
                   "off, not 'true'"]


@pytest.mark.slow
def test_placed_corners_grow_away_from_the_openings_and_the_frames_stay_square():
    """A generated scene of four windows: unturned, one of the cube's upper corners lies
    inside a window and the grown mesh's valence-3 node sits on its side. With
    ``place_corners`` (its default, "auto") the start turns 59 degrees, noted in the
    model's notes; the eight valence-3 nodes grow to within 8 degrees of the corners'
    directions, every upper one at least 1.5 edge lengths from every opening, and no
    frame has a corner more than 45 degrees off square."""
    from zora.apps.quadmesher.startturn import CORNER_ELEVATION, corner_turn, opening_gaps

    path = str(Path(__file__).parent / "scenes" / "four_windows.json")
    sc = read(path)
    assert corner_turn(sc) == 59.0
    model = quadmesher(scene=path)
    mesher = model.find("mesher")
    assert mesher.placed_turn == 59.0
    assert any("place_corners turned the start +59 degrees" in n for n in model.notes())
    assert model.run(until_stable=True, max_steps=20_000).stable
    pos, _ = mesher.mesh_geometry()
    ids = np.array(mesher.mesh.nodes())
    rays = pos[mesher.mesh.valences(ids) == 3] - sc.centre
    rays /= np.linalg.norm(rays, axis=1)[:, None]
    assert len(rays) == 8
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    turn = np.radians(59.0)
    cube = cube @ np.array([[np.cos(turn), np.sin(turn), 0.0],
                            [-np.sin(turn), np.cos(turn), 0.0], [0.0, 0.0, 1.0]])
    cube[:, :2] *= np.cos(np.radians(CORNER_ELEVATION)) / np.sqrt(2.0 / 3.0)
    cube[:, 2] *= np.sin(np.radians(CORNER_ELEVATION)) * np.sqrt(3.0)
    off = np.degrees(np.arccos(np.clip(rays @ cube.T, -1, 1))).min(axis=1)
    assert off.max() < 8.0, off
    upper = rays[rays[:, 2] > 0]
    gap = min(opening_gaps(upper, o, sc.centre).min() for o in sc.openings)
    assert gap * sc.radius / sc.edge_length > 1.5
    metrics = model.metrics()
    assert metrics["frame_angle_deviation_max_deg"] < 45.0
    assert all(t.met(metrics) for t in model.targets())


def test_a_frame_far_off_square_is_noted_after_the_run_and_at_export(settled, tmp_path,
                                                                      capsys):
    """The settled built-in has no frame corner over 60 degrees off square (worst 37), so
    no note. With one node of frame 1 moved nine tenths of the way onto the line between
    its two neighbours in the frame, that corner is over 150 degrees (not folded): the
    model's notes name F001, and ``zora export`` prints the note on its way to the cut
    list, whose rows for F001 are there."""
    from zora.apps.quadmesher.frames import kept_faces
    from zora.apps.quadmesher.metrics import off_square_frames

    path, _ = settled_pavilion(settled)
    model = zora.load(path)
    mesher = model.find("mesher")
    assert mesher.settled() and off_square_frames(mesher) == []
    assert not any("off square" in note for note in model.notes())
    _, faces = kept_faces(mesher)
    a, b, c = faces[0][:3]
    pos = mesher.nodes.positions.copy()
    pos[b] = 0.5 * (pos[a] + pos[c]) + 0.1 * (pos[b] - 0.5 * (pos[a] + pos[c]))
    mesher.nodes.positions = pos
    frames = off_square_frames(mesher)
    assert frames[0][0] == "F001" and frames[0][1] > 60.0
    named = f"F001 ({frames[0][1]:.0f})"
    assert any(named in note for note in model.notes())
    bent = tmp_path / "bent.xml"
    zora.save(model, bent)
    capsys.readouterr()
    assert main(["export", str(bent), "--to", "cutlist", "-o", str(tmp_path / "c.csv")]) == 0
    err = capsys.readouterr().err
    assert "zora export: note: " in err and named in err
    assert "F001-1," in (tmp_path / "c.csv").read_text()


@pytest.mark.slow
def test_zora_run_notes_the_frames_far_off_square_once_settled(tmp_path, capsys):
    """The four-window scene unturned (``place_corners=off``; chosen so: a valence-3
    node settles on a window's corner) settles with frames more than 60 degrees off
    square: ``zora run`` notes them after the run, not before (nothing has settled
    then), by ids the cut list has."""
    import re

    path = str(Path(__file__).parent / "scenes" / "four_windows.json")
    state = tmp_path / "four.xml"
    capsys.readouterr()
    assert main(["run", "quadmesher", "--scene", path, "--set", "place_corners=off",
                 "--until-stable", "--quiet", "--out", str(state)]) == 0
    err = capsys.readouterr().err
    notes = [line for line in err.splitlines() if "off square" in line]
    assert len(notes) == 1 and notes[0].startswith("zora run: note: ")
    ids = re.findall(r"(F\d+) \((\d+)\)", notes[0])
    assert ids and all(int(dev) > 60 for _, dev in ids)
    assert main(["export", str(state), "--to", "cutlist", "-o", str(tmp_path / "c.csv")]) == 0
    rows = (tmp_path / "c.csv").read_text()
    assert all(f"{fid}-1," in rows for fid, _ in ids)
