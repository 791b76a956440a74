"""The digital chain: CLI save/resume/checkpoint, exporters read back by other tools, XSLT."""

from __future__ import annotations

import csv
import json

import ezdxf
import numpy as np
import rhino3dm
import trimesh

import zora
from zora.apps.examples.hanging_net import hanging_net
from zora.cli import main


def test_run_save_and_continue_equals_one_long_run(tmp_path, capsys):
    a, b, c = tmp_path / "a.xml", tmp_path / "b.xml", tmp_path / "c.xml"
    assert main(["run", "hanging-net", "--steps", "60", "--set", "rows=5", "--out", str(a)]) == 0
    assert main(["run", str(a), "--steps", "40", "--out", str(b)]) == 0
    assert main(["run", "hanging-net", "--steps", "100", "--set", "rows=5", "--out",
                 str(c)]) == 0
    capsys.readouterr()
    mb, mc = zora.load(b), zora.load(c)
    assert mb.step_count == mc.step_count == 100
    assert np.array_equal(mb.find("net").positions, mc.find("net").positions)


def test_checkpoint_every_k_steps(tmp_path, capsys, monkeypatch):
    import zora.io.writer as writer

    saved_at = []
    real = writer.save

    def spy(model, path):
        saved_at.append(model.step_count)
        real(model, path)

    monkeypatch.setattr(writer, "save", spy)
    monkeypatch.setattr("zora.io.save", spy)
    out = tmp_path / "ck.xml"
    assert main(["run", "hanging-net", "--steps", "25", "--set", "rows=3",
                 "--checkpoint-every", "10", "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert saved_at == [10, 20, 25]
    assert zora.load(out).step_count == 25


def test_validate_prints_ok(tmp_path, capsys):
    path = tmp_path / "s.xml"
    zora.save(hanging_net(rows=3, cols=3), path)
    assert main(["validate", str(path)]) == 0
    assert capsys.readouterr().out == "ok\n"


def exported(tmp_path, fmt, model=None):
    model = model or hanging_net(rows=4, cols=3)
    model.add(zora.Block(position=(5, 5, 1), size=(1, 2, 3), name="block"))
    state = tmp_path / "state.xml"
    zora.save(model, state)
    out = tmp_path / f"out.{fmt}"
    assert main(["export", str(state), "--to", fmt, "-o", str(out)]) == 0
    return model, out


def test_obj_reads_back(tmp_path, capsys):
    model, out = exported(tmp_path, "obj")
    text = out.read_text().splitlines()
    vertices = [ln for ln in text if ln.startswith("v ")]
    lines = [ln for ln in text if ln.startswith("l ")]
    faces = [ln for ln in text if ln.startswith("f ")]
    assert len(lines) == len(model.find("edges")) == 17
    assert len(faces) == 6 and all(len(f.split()) == 5 for f in faces)
    assert len(vertices) == 12 + 8  # the springs index the net's own vertices
    coords = np.array([[float(x) for x in v.split()[1:]] for v in vertices])
    net = model.find("net").positions
    assert np.array_equal(coords[:12], net)
    ends = np.array([[int(i) - 1 for i in ln.split()[1:]] for ln in lines])
    assert ends.max() < 12
    pairs = model.find("edges").pairs
    assert {tuple(sorted(e)) for e in ends.tolist()} == {tuple(sorted(p))
                                                         for p in pairs.tolist()}
    mesh = trimesh.load(out, force="mesh", process=False)
    assert len(mesh.faces) == 12  # six quads, triangulated by trimesh


def test_dxf_reads_back_with_ezdxf(tmp_path, capsys):
    _model, out = exported(tmp_path, "dxf")
    doc = ezdxf.readfile(out)
    msp = doc.modelspace()
    assert {"net", "edges", "hanging-net"} <= {layer.dxf.name for layer in doc.layers}
    assert len(msp.query("LINE[layer=='edges']")) == 17
    assert len(msp.query("POINT[layer=='net']")) == 12
    meshes = msp.query("POLYLINE")
    assert len(meshes) == 1 and meshes[0].is_poly_face_mesh


def test_3dm_reads_back_with_rhino3dm(tmp_path, capsys):
    _model, out = exported(tmp_path, "3dm")
    f = rhino3dm.File3dm.Read(str(out))
    layers = {layer.Name: i for i, layer in enumerate(f.Layers)}
    assert {"net", "edges", "hanging-net"} <= set(layers)
    kinds = [(type(o.Geometry).__name__, o.Attributes.LayerIndex) for o in f.Objects]
    assert kinds.count(("LineCurve", layers["edges"])) == 17
    assert kinds.count(("Point", layers["net"])) == 12
    assert kinds.count(("Mesh", layers["hanging-net"])) == 1


def test_csv_vrml_json(tmp_path, capsys):
    _model, out = exported(tmp_path, "csv")
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 12 and rows[0]["layer"] == "net"
    _, out = exported(tmp_path, "vrml")
    text = out.read_text()
    assert text.startswith("#VRML V2.0 utf8") and text.count("Box {") == 12
    # each layer a named identity Transform: VTK's importer (ParaView's) misplaces a
    # Shape directly inside a Group (checked with vtkVRMLImporter 9.7: the mesh's
    # matrix uninitialised in a Group, the identity in a Transform)
    assert "Group" not in text
    assert [line.split()[1] for line in text.splitlines() if line.startswith("DEF ")] == [
        "net", "edges", "hanging_net"]
    assert all(line.startswith(("#", "DEF ", "  Transform", "  Shape", "] }"))
               for line in text.splitlines())
    _, out = exported(tmp_path, "json")
    data = json.loads(out.read_text())
    assert {layer["name"] for layer in data["layers"]} == {"net", "edges", "hanging-net"}


def test_unknown_format_is_a_usage_error(tmp_path, capsys):
    state = tmp_path / "s.xml"
    zora.save(hanging_net(rows=2, cols=2), state)
    assert main(["export", str(state), "--to", "stl", "-o", str(tmp_path / "x")]) == 2
    assert "unknown export format 'stl'" in capsys.readouterr().err


def test_shipped_stylesheets(tmp_path, capsys):
    m = hanging_net(rows=3, cols=4)
    a = m.add(zora.Particle(position=(10, 0, 0), name="p"))
    b = m.add(zora.Particle(position=(10, 1, 0.5), name="q"))
    m.add(zora.Spring(a, b, stiffness=1.0))
    state = tmp_path / "s.xml"
    zora.save(m, state)
    results = {}
    for sheet in ("particles-csv", "vrml", "cad-lines"):
        out = tmp_path / f"{sheet}.txt"
        assert main(["export", str(state), "--xsl", sheet, "-o", str(out)]) == 0
        results[sheet] = out.read_text()
    rows = list(csv.reader(results["particles-csv"].splitlines()))
    assert rows[0] == ["component", "index", "x", "y", "z"] and len(rows) == 1 + 2 + 12
    assert ["7", "0", "10.0", "1.0", "0.5"] in rows or any(r[2:] == ["10.0", "1.0", "0.5"]
                                                            for r in rows)
    lines = results["cad-lines"].splitlines()
    assert len(lines) == len(m.find("edges")) + 1
    assert "_Line 10.0,0.0,0.0 10.0,1.0,0.5" in lines
    first = lines[1] if lines[0].startswith("_Line 10.0") else lines[0]
    p0, p1 = (np.array([float(v) for v in part.split(",")]) for part in first.split()[1:])
    pos = m.find("net").positions
    assert np.array_equal(p0, pos[0]) and np.array_equal(p1, pos[1])
    assert results["vrml"].startswith("#VRML V2.0 utf8")
    assert results["vrml"].count("Box {") == 14
    capsys.readouterr()
    assert main(["export", "--list"]) == 0
    listing = capsys.readouterr().out
    assert "cad-lines" in listing and "dxf" in listing
    # each application's exporter of a format with its own options under it
    lines = listing.splitlines()
    ifc = next(k for k, line in enumerate(lines) if line.startswith("  ifc "))
    assert "Twister" in lines[ifc] and "slab_thickness" in lines[ifc + 1]
    assert "column_material" in lines[ifc + 2] and "QuadMesher" in lines[ifc + 3]
    assert "--opt" not in lines[ifc + 4]
