"""The QuadMesher: the shape grammar's invariants, the growing mesh, scenes, exports."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

import zora
from zora.apps.quadmesher import quadmesher
from zora.apps.quadmesher.scene import SceneError, pavilion, read
from zora.apps.quadmesher.topology import QuadMesh, rhombic_dodecahedron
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
@given(st.lists(st.tuples(st.sampled_from(["split", "collapse", "doublet"]),
                          st.integers(0, 10_000), st.integers(0, 7)), max_size=60))
def test_grammar_keeps_a_closed_quad_manifold(ops):
    _, faces = rhombic_dodecahedron()
    mesh = QuadMesh(faces)
    fresh = 1000
    for op, pick, k in ops:
        if op == "split":
            nodes = mesh.nodes()
            v = nodes[pick % len(nodes)]
            if mesh.split(v, k, fresh) is not None:
                fresh += 1
        elif op == "collapse" and len(mesh.faces) > 6:
            fids = sorted(mesh.faces)
            mesh.collapse(fids[pick % len(fids)], k % 2)
        else:
            nodes = [v for v in mesh.nodes() if mesh.valence(v) == 2]
            if nodes:
                mesh.remove_doublet(nodes[pick % len(nodes)])
        check_closed_quad_manifold(mesh)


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


def assert_mesh_targets(metrics, edge_length):
    assert metrics["all_quads"] and metrics["closed_manifold"]
    assert metrics["euler_characteristic"] == 2
    assert abs(metrics["edge_length_mean_m"] - edge_length) / edge_length < 0.10
    assert metrics["edge_length_cv"] < 0.15
    assert metrics["sphere_distance_max"] < 0.01


@pytest.mark.parametrize("scene", ["", "examples/scenes/lantern.json"])
def test_mesh_grows_and_settles(scene):
    m = quadmesher(scene=scene)
    result = m.run(until_stable=True, max_steps=8000)
    assert result.stable
    mesher = m.find("mesher")
    assert mesher.radius == mesher.target_radius
    assert_mesh_targets(m.metrics(), mesher.edge_length)
    assert m.metrics()["faces"] > 12 * 10


def test_resume_is_exact_through_topology_edits(tmp_path):
    straight = quadmesher()
    straight.run(steps=300)
    first = quadmesher()
    first.run(steps=150)
    zora.save(first, tmp_path / "s.xml")
    resumed = zora.load(tmp_path / "s.xml")
    resumed.run(steps=150)
    assert np.array_equal(straight.world.bodies.col("pos"), resumed.world.bodies.col("pos"))
    assert np.array_equal(straight.find("mesher").mesh.face_array().shape,
                          resumed.find("mesher").mesh.face_array().shape)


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


def test_frames_and_cut_list(tmp_path, capsys):
    import csv

    import ezdxf
    import rhino3dm

    m = quadmesher()
    m.run(until_stable=True, max_steps=8000)
    state = tmp_path / "pavilion.xml"
    zora.save(m, state)
    for fmt in ("frames-obj", "frames-dxf", "frames-3dm", "cutlist"):
        assert main(["export", str(state), "--to", fmt, "-o", str(tmp_path / fmt)]) == 0
    capsys.readouterr()
    from zora.apps.quadmesher.frames import kept_faces

    mesher = m.find("mesher")
    pos, kept = kept_faces(mesher)
    assert 0 < len(kept) < m.metrics()["faces"]  # floor and openings are left out
    assert (pos[kept].mean(axis=1)[:, 2] > 0.0).all()
    rows = list(csv.DictReader((tmp_path / "cutlist").open()))
    assert len(rows) == 4 * len(kept)
    assert all(0.1 < float(r["length_m"]) < 1.0 for r in rows)
    assert all(0 < float(r["mitre_start_deg"]) < 90 for r in rows)
    doc = ezdxf.readfile(tmp_path / "frames-dxf")
    assert len(doc.modelspace().query("POLYLINE[layer=='FRAMES']")) == len(rows)
    f = rhino3dm.File3dm.Read(str(tmp_path / "frames-3dm"))
    assert len(f.Objects) == len(rows)
    obj = (tmp_path / "frames-obj").read_text()
    assert obj.count("\nf ") == 6 * len(rows)
