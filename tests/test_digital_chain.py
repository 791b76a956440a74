"""The digital chain read by the users' own tools: boards as solids, cutting sheets, DXF,
3DM, OBJ, IFC, glTF, COMPAS, SVG, DXF habitats in any unit, Design Explorer, file modes.

Every file is read back with an independent library (trimesh, ezdxf's audit, rhino3dm,
ifcopenshell, compas, shapely, scipy, pygltflib), never with the project's own readers.
"""

from __future__ import annotations

import csv
import json
import math
import os
import stat
from typing import Any

import ezdxf
import ezdxf.recover
import numpy as np
import pytest
import rhino3dm
import trimesh
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

import zora
from zora.cli import main
from zora.io.exporters.ifcfile import CATEGORY_COLOURS

# the module's exported frames are made once: its tests stay on one xdist worker
pytestmark = pytest.mark.xdist_group("frames")


def export(state, fmt, out, *opts):
    args = ["export", str(state), "--to", fmt, "-o", str(out)]
    for opt in opts:
        args += ["--opt", opt]
    assert main(args) == 0, fmt
    return out


@pytest.fixture(scope="module")
def frames(pavilion_state, tmp_path_factory):
    """The pavilion's boards as OBJ, DXF, 3DM, the cut list, and the model."""
    folder = tmp_path_factory.mktemp("frames")
    out = {fmt: export(pavilion_state, fmt, folder / f"f.{suffix}")
           for fmt, suffix in (("frames-obj", "obj"), ("frames-dxf", "dxf"),
                               ("frames-3dm", "3dm"), ("cutlist", "csv"))}
    out["rows"] = list(csv.DictReader(out["cutlist"].open()))
    out["model"] = zora.load(pavilion_state)
    return out


def board_solids(obj_path):
    scene = trimesh.load_scene(obj_path, split_objects=True, process=False)
    return {name: mesh for name, mesh in scene.geometry.items()}


def assert_valid_3dm(f: rhino3dm.File3dm) -> None:
    """Every object passes openNURBS's own check (what Rhino's Check and SelBadObjects
    run), with its log on failure."""
    for o in f.Objects:
        valid, log = o.Geometry.IsValidWithLog
        assert valid, f"{o.Attributes.Name or type(o.Geometry).__name__}: {log}"


def assert_materials(fi: Any, expected: dict[str, str]) -> None:
    """Every element of the IFC file has the material ``expected`` names for its class,
    of that IFC category, and ifcopenshell's geometry reads its surface colour."""
    import ifcopenshell.geom
    from ifcopenshell.util.element import get_material

    elements = fi.by_type("IfcElement")
    assert elements
    for element in elements:
        material = get_material(element)
        assert material is not None, element.Name
        assert material.Name == material.Category == expected[element.is_a()]
    for element in {e.is_a(): e for e in elements}.values():
        shape = ifcopenshell.geom.create_shape(ifcopenshell.geom.settings(), element)
        (shown,) = shape.geometry.materials
        colour = (shown.diffuse.r(), shown.diffuse.g(), shown.diffuse.b())
        assert colour == pytest.approx(CATEGORY_COLOURS[expected[element.is_a()]])


def halfspaces(mesh: trimesh.Trimesh) -> np.ndarray:
    """The solid as half-spaces n.x + d <= 0 (one per face plane)."""
    normals, origins = mesh.face_normals, mesh.triangles[:, 0]
    return np.column_stack([normals, -(normals * origins).sum(axis=1)])


def overlap_volume(a: trimesh.Trimesh, b: trimesh.Trimesh) -> float:
    """Volume (m^3) common to two convex solids (scipy: linprog + half-space hull)."""
    H = np.vstack([halfspaces(a), halfspaces(b)])
    A, c = H[:, :3], H[:, 3]
    norm = np.linalg.norm(A, axis=1)
    res = linprog([0, 0, 0, -1], A_ub=np.column_stack([A, norm]), b_ub=-c,
                  bounds=[(None, None)] * 3 + [(0, 1)])
    if res.status != 0 or res.x[3] < 1e-7:
        return 0.0  # no interior in common
    return ConvexHull(HalfspaceIntersection(H, res.x[:3]).intersections).volume


def test_every_board_is_a_closed_outward_solid_of_the_board_size(frames):
    solids = board_solids(frames["frames-obj"])
    rows = {r["id"]: r for r in frames["rows"]}
    mesher = frames["model"].find("mesher")
    assert set(solids) == set(rows) and len(rows) == 4 * frames["model"].metrics()["frames"]
    for name, mesh in solids.items():
        assert mesh.is_watertight and mesh.is_winding_consistent, name
        assert mesh.volume > 0, name  # outward normals
        assert mesh.is_convex, name
        row = rows[name]
        # thickness: the distance between the two largest faces' planes
        assert float(row["thickness_m"]) == pytest.approx(mesher.board_thickness, abs=1e-4)
        assert float(row["depth_m"]) == pytest.approx(mesher.board_depth, abs=1e-4)
        assert float(row["volume_m3"]) == pytest.approx(mesh.volume, rel=1e-3)
        # the volume lies between the inner and outer length times depth and thickness
        lo = float(row["inner_length_m"]) * mesher.board_depth * mesher.board_thickness
        hi = float(row["outer_length_m"]) * mesher.board_depth * mesher.board_thickness
        assert 0.8 * lo < mesh.volume < 1.05 * hi, name


def test_boards_stand_perpendicular_on_the_sphere(frames):
    """Each board's big faces contain the sphere's radius: their normals are square to
    the direction from the centre."""
    centre = frames["model"].find("mesher").scene().centre
    for name, mesh in list(board_solids(frames["frames-obj"]).items())[::17]:
        big = np.argsort(mesh.area_faces)[-4:]  # the two big faces, two triangles each
        mid = mesh.vertices.mean(axis=0)
        radial = (mid - centre) / np.linalg.norm(mid - centre)
        assert np.abs(mesh.face_normals[big] @ radial).max() < 0.06, name


def test_boards_of_a_frame_meet_in_true_mitres_without_overlap(frames):
    solids = board_solids(frames["frames-obj"])
    by_frame: dict[str, list[str]] = {}
    for name in solids:
        by_frame.setdefault(name.split("-")[0], []).append(name)
    total = sum(m.volume for m in solids.values())
    common, touching = 0.0, 0
    for names in by_frame.values():
        names.sort()
        assert len(names) == 4
        for k in range(4):
            a, b = solids[names[k]], solids[names[(k + 1) % 4]]
            common += overlap_volume(a, b)
            # they touch: the mitre faces of the two share their outer edge
            close = np.min(np.linalg.norm(a.vertices[:, None] - b.vertices[None], axis=2),
                           axis=1)
            touching += int((close < 1e-9).sum() >= 2)
    assert common < 1e-3 * total
    assert touching == 4 * len(by_frame)


def test_boards_of_neighbouring_frames_do_not_overlap(frames):
    solids = board_solids(frames["frames-obj"])
    names = sorted(solids)
    centres = np.array([solids[n].vertices.mean(axis=0) for n in names])
    common = 0.0
    checked = 0
    for i in range(0, len(names), 7):
        near = np.argsort(np.linalg.norm(centres - centres[i], axis=1))[1:7]
        for j in near:
            if names[j].split("-")[0] != names[i].split("-")[0]:
                common += overlap_volume(solids[names[i]], solids[names[j]])
                checked += 1
    assert checked > 100
    assert common < 1e-3 * sum(solids[n].volume for n in names[::7])


def test_cut_list_angles_are_measured_on_the_solids(frames):
    """The mitre in the cut list is the angle between the end cut and the outer face of
    the same solid, measured here with trimesh's face normals."""
    solids = board_solids(frames["frames-obj"])
    centre = frames["model"].find("mesher").scene().centre
    for row in frames["rows"][::11]:
        mesh = solids[row["id"]]
        # the outer face: the big face whose normal points away from its own board,
        # the end faces: the two small faces at the ends of the long axis
        facets = [(mesh.facets_normal[k], mesh.facets_area[k], mesh.facets_origin[k])
                  for k in range(len(mesh.facets))]
        facets.sort(key=lambda f: -f[1])
        big = facets[:2]
        mid = mesh.vertices.mean(axis=0)
        radial = (mid - centre) / np.linalg.norm(mid - centre)
        ends = [f for f in facets[2:] if abs(f[0] @ radial) < 0.5]
        assert len(ends) == 2
        outer = min(big, key=lambda f: abs(f[0] @ (mid - f[2])))  # either face plane
        mitres = sorted(180 - math.degrees(math.acos(np.clip(outer[0] @ e[0], -1, 1)))
                        for e in ends)
        other = [180 - math.degrees(math.acos(np.clip(-outer[0] @ e[0], -1, 1)))
                 for e in ends]
        listed = sorted([float(row["start_mitre_deg"]), float(row["end_mitre_deg"])])
        # measured from the outer face (45 at a square corner) or, seen from the inner
        # face, its supplement: the listed pair must be one of the two
        assert np.allclose(mitres, listed, atol=0.02) or \
            np.allclose(sorted(other), listed, atol=0.02), (row["id"], mitres, listed)
    lengths = [float(r["outer_length_m"]) for r in frames["rows"]]
    assert min(lengths) > 0.05 and max(lengths) < 1.0
    # a frame's four mitres at the same corner are equal halves: board k's end equals
    # board k+1's start
    rows = {r["id"]: r for r in frames["rows"]}
    for r in frames["rows"][::4]:
        frame, side = r["id"].rsplit("-", 1)
        nxt = rows[f"{frame}-{int(side) % 4 + 1}"]
        assert float(r["end_mitre_deg"]) == pytest.approx(float(nxt["start_mitre_deg"]),
                                                          abs=0.011)


def test_board_ids_name_the_objects_in_every_format(frames):
    ids = {r["id"] for r in frames["rows"]}
    f = rhino3dm.File3dm.Read(str(frames["frames-3dm"]))
    names = set()
    assert_valid_3dm(f)
    corners = {name: np.asarray(mesh.vertices) for name, mesh in
               board_solids(frames["frames-obj"]).items()}
    for o in f.Objects:
        assert isinstance(o.Geometry, rhino3dm.Brep) and o.Geometry.IsSolid
        assert len(o.Geometry.Faces) == 6 and len(o.Geometry.Edges) == 12
        user = dict(o.Attributes.GetUserStrings())
        assert user["id"] == o.Attributes.Name
        names.add(o.Attributes.Name)
        # the polysurface's corners are the board's, as in the OBJ and the cut list
        v = o.Geometry.Vertices
        at = np.array([[v[k].Location.X, v[k].Location.Y, v[k].Location.Z]
                       for k in range(len(v))])
        own = corners[o.Attributes.Name]
        assert len(at) == 8
        assert np.abs(np.sort(at, axis=0) - np.sort(own, axis=0)).max() < 1e-9
    assert names == ids
    assert f.Layers[0].Name == "FRAMES" and f.Layers[0].Color[:3] != (0, 0, 0)
    doc, auditor = ezdxf.recover.readfile(frames["frames-dxf"])
    assert not auditor.has_errors and not doc.audit().has_errors
    refs = doc.modelspace().query("INSERT[layer=='FRAMES']")
    assert {ref.get_attrib_text("ID") for ref in refs} == ids
    assert {ref.dxf.name for ref in refs} == ids
    assert doc.header["$INSUNITS"] == 6
    lo, hi = doc.header["$EXTMIN"], doc.header["$EXTMAX"]
    assert -3 < lo[0] < hi[0] < 3 and -3 < lo[2] < hi[2] < 4


def test_cutting_sheets_lay_every_board_once_without_overlap(frames, pavilion_state,
                                                              tmp_path, capsys):
    import shapely
    from shapely.geometry import Polygon

    capsys.readouterr()
    out = export(pavilion_state, "sheets-dxf", tmp_path / "sheets.dxf",
                 "sheet_width=1.2", "sheet_height=0.6", "spacing=0.012")
    summary = capsys.readouterr().out
    assert "sheets of 1.2 x 0.6 m" in summary and "material yield" in summary
    doc, _ = ezdxf.recover.readfile(out)
    assert not doc.audit().has_errors
    assert doc.header["$INSUNITS"] == 4  # millimetres, as CAM software expects
    msp = doc.modelspace()
    sheets = [Polygon([p[:2] for p in e.get_points()]) for e in
              msp.query("LWPOLYLINE[layer=='SHEETS']")]
    cuts = [e for e in msp.query("LWPOLYLINE[layer=='CUT']")]
    assert all(e.closed for e in cuts)
    outlines = [Polygon([p[:2] for p in e.get_points()]) for e in cuts]
    texts = [(t.dxf.text, t.dxf.align_point) for t in msp.query("TEXT[layer=='IDS']")]
    ids = [t for t, _ in texts]
    assert sorted(ids) == sorted(r["id"] for r in frames["rows"])  # every board once
    assert all(o.is_valid and o.area > 0 for o in outlines)
    n_sheets = int(summary.split(" on ")[1].split()[0])
    assert len(sheets) == n_sheets
    for o in outlines:  # each outline on exactly one sheet
        assert sum(s.contains(o) for s in sheets) == 1
    tree = shapely.STRtree(outlines)
    for i, o in enumerate(outlines):
        for j in tree.query(o.buffer(11.9)):  # millimetres
            if j != i:
                assert o.distance(outlines[j]) >= 11.9, (i, j)
    # each id sits inside its outline
    for text, at in texts:
        assert len(tree.query(shapely.Point(at[0], at[1]), predicate="within")) == 1, text
    # the outline is as long as the board's outer edge (mm), the mitred end its end line
    rows = {r["id"]: r for r in frames["rows"]}
    for text, at in texts[::23]:
        o = next(o for o in outlines if o.contains(shapely.Point(at[0], at[1])))
        rect = o.minimum_rotated_rectangle
        side = max(np.linalg.norm(np.diff(np.asarray(rect.exterior.coords)[:3], axis=0),
                                  axis=1))
        assert side == pytest.approx(1000 * float(rows[text]["outer_length_m"]), rel=0.03)
    used = sum(o.area for o in outlines) / (n_sheets * 1200 * 600)
    assert f"{100 * used:.1f} %" in summary
    svg = export(pavilion_state, "sheets-svg", tmp_path / "sheets.svg", "sheet_width=1.2",
                 "sheet_height=0.6")
    from lxml import etree

    root = etree.parse(str(svg)).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    assert len(root.findall(".//s:path[@class='cut']", ns)) == len(rows)


def test_a_board_too_long_for_the_sheet_is_one_line_and_nothing_written(pavilion_state,
                                                                         tmp_path, capsys):
    out = tmp_path / "sheets.dxf"
    assert main(["export", str(pavilion_state), "--to", "sheets-dxf", "-o", str(out),
                 "--opt", "sheet_width=0.2"]) == 2
    err = capsys.readouterr().err
    assert "does not fit on a 0.2 x 1.25 m sheet" in err and err.count("\n") == 1
    assert not out.exists()
    for bad, reason in (("sheet_width=-1", "within"), ("spacing=x", "expected float"),
                        ("colour=red", "has no option 'colour'"), ("units=ft", "choose")):
        assert main(["export", str(pavilion_state), "--to", "sheets-dxf", "-o", str(out),
                     "--opt", bad]) == 2
        assert reason in capsys.readouterr().err
    assert not out.exists()


def test_boards_too_thick_for_their_frame_or_too_deep_are_refused():
    """A square frame of 1 m sides on a sphere of 100 m: 45-degree mitres meet at half
    the side, so boards up to about 0.5 m thick are convex solids of positive volume
    and thicker ones are refused with the most that fits; boards deeper than the
    radius are refused too."""
    from zora.apps.quadmesher.boards import all_boards, board_notes

    radius, centre = 100.0, np.zeros(3)
    square = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    pos = np.column_stack([square, np.sqrt(radius**2 - (square**2).sum(axis=1))])
    for thickness in (0.02, 0.3, 0.49):
        for b in all_boards(pos, np.array([[0, 1, 2, 3]]), centre, 0.1, thickness):
            mesh = trimesh.Trimesh(b.vertices, [t for f in b.faces
                                                for t in ((f[0], f[1], f[2]),
                                                          (f[0], f[2], f[3]))])
            assert mesh.is_watertight and mesh.is_convex and mesh.volume > 0, thickness
            assert b.length_inner() == pytest.approx(1 - 2 * thickness, abs=1e-3)
    with pytest.raises(ValueError, match=r"boards 0.51 m thick do not fit it .*at most "
                                         r"0.49\d m fits"):
        all_boards(pos, np.array([[0, 1, 2, 3]]), centre, 0.1, 0.51)
    with pytest.raises(ValueError, match="boards 101 m deep reach past the sphere's centre"):
        all_boards(pos, np.array([[0, 1, 2, 3]]), centre, 101.0, 0.02)
    assert board_notes(0.02, 0.1, 1.0, radius) == []
    assert len(board_notes(0.5, 100.0, 1.0, radius)) == 2


def test_boards_too_thick_for_the_pavilion_are_refused_and_nothing_is_written(
        pavilion_state, tmp_path, capsys):
    """Every format with boards exits 2 on boards thicker than the tightest frame
    allows, naming that frame and the limit, and leaves a file already there as it was;
    just under the limit every board is a convex solid of positive volume."""
    model = zora.load(pavilion_state)
    mesher = model.find("mesher")
    mesher.board_thickness = 0.35
    thick = tmp_path / "thick.xml"
    zora.save(model, thick)
    limit = None
    for fmt in ("frames-obj", "frames-dxf", "frames-3dm", "cutlist", "sheets-dxf",
                "sheets-svg", "ifc", "glb"):
        out = tmp_path / f"out-{fmt}"
        out.write_text("kept")
        assert main(["export", str(thick), "--to", fmt, "-o", str(out)]) == 2, fmt
        err = [line for line in capsys.readouterr().err.splitlines() if "note:" not in line]
        assert len(err) == 1 and "boards 0.35 m thick do not fit" in err[0], err
        limit = float(err[0].split("at most ")[1].split(" m")[0])
        assert out.read_text() == "kept"
    assert 0.01 < limit < 0.35
    mesher.board_thickness = limit
    zora.save(model, thick)
    solids = board_solids(export(thick, "frames-obj", tmp_path / "limit.obj"))
    assert all(m.volume > 0 and m.is_convex for m in solids.values())


def test_pavilion_mesh_files(pavilion_state, tmp_path, capsys):
    import compas
    import ifcopenshell
    import ifcopenshell.validate
    import pygltflib

    model = zora.load(pavilion_state)
    pos, faces = model.find("mesher").mesh_geometry()
    dxf = export(pavilion_state, "dxf", tmp_path / "m.dxf")
    doc = ezdxf.readfile(dxf)
    assert not doc.audit().has_errors
    msp = doc.modelspace()
    assert {e.dxf.layer for e in msp} == {"MESH", "EDGES"}  # no spokes, no diagonals
    colours = [layer.rgb for layer in doc.layers if layer.dxf.name in ("MESH", "EDGES")]
    assert len(set(colours)) == 2
    mesh = msp.query("POLYLINE[layer=='MESH']")[0]
    assert mesh.is_poly_face_mesh and len(list(mesh.faces())) == len(faces)
    assert len(msp.query("LINE[layer=='EDGES']")) == 2 * len(faces)  # closed quad mesh
    f3 = rhino3dm.File3dm.Read(str(export(pavilion_state, "3dm", tmp_path / "m.3dm")))
    meshes = [o for o in f3.Objects if isinstance(o.Geometry, rhino3dm.Mesh)]
    assert len(meshes) == 1 and meshes[0].Geometry.Faces.QuadCount == len(faces)
    assert meshes[0].Geometry.IsClosed
    assert_valid_3dm(f3)
    nodes = meshes[0].Geometry.Vertices  # in double precision, not Rhino's float copy
    at = np.array([[p.X, p.Y, p.Z] for p in map(nodes.Point3dAt, range(len(nodes)))])
    assert np.array_equal(np.sort(at, axis=0), np.sort(pos, axis=0))
    # Rhino 7 on request
    assert main(["export", str(pavilion_state), "--to", "frames-3dm", "-o",
                 str(tmp_path / "r7.3dm"), "--opt", "rhino=7"]) == 0
    assert rhino3dm.File3dm.ReadArchiveVersion(str(tmp_path / "r7.3dm")) == 70
    assert_valid_3dm(rhino3dm.File3dm.Read(str(tmp_path / "r7.3dm")))
    # COMPAS
    cm = compas.json_load(str(export(pavilion_state, "compas", tmp_path / "m.json")))
    from compas.datastructures import Mesh as CompasMesh

    assert isinstance(cm, CompasMesh)
    assert cm.number_of_faces() == len(faces) and cm.number_of_vertices() == len(pos)
    assert all(len(cm.face_vertices(f)) == 4 for f in cm.faces())
    assert cm.is_closed() and cm.is_manifold() and cm.euler() == 2
    assert sum(cm.face_attribute(f, "built") for f in cm.faces()) == \
        model.metrics()["frames"]
    # glTF: the mesh and a node per board, upright (y-up)
    glb = export(pavilion_state, "glb", tmp_path / "m.glb")
    gltf = pygltflib.GLTF2().load(str(glb))
    names = {n.name for n in gltf.nodes}
    assert "pavilion mesh" in names and "F001-1" in names
    assert_buffer_targets(gltf)
    scene = trimesh.load_scene(glb)
    (_, y0, _), (_, y1, _) = scene.bounds
    assert y1 - y0 == pytest.approx(pos[:, 2].max() - pos[:, 2].min(), rel=1e-3)
    # IFC: a member per board, valid
    ifc = export(pavilion_state, "ifc", tmp_path / "m.ifc")
    fi = ifcopenshell.open(str(ifc))
    members = fi.by_type("IfcMember")
    assert len(members) == 4 * model.metrics()["frames"]
    assert {m.Name for m in members} >= {"F001-1", "F001-4"}
    assert_materials(fi, {"IfcMember": "wood"})
    # the schema check, on the frames of the start (the same writer; validating 804
    # members takes half a minute): the cube's 24 quads less the 2 below the floor
    from zora.apps.quadmesher import quadmesher

    begun = quadmesher()
    zora.save(begun, tmp_path / "start.xml")
    start = ifcopenshell.open(str(export(tmp_path / "start.xml", "ifc", tmp_path / "s.ifc")))
    assert begun.metrics()["frames"] == 22
    assert len(start.by_type("IfcMember")) == 4 * 22
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(start, logger)
    assert logger.statements == []
    capsys.readouterr()


def assert_buffer_targets(gltf: Any) -> None:
    """Every buffer view a mesh's vertex attributes read is marked ARRAY_BUFFER, every one
    its indices read ELEMENT_ARRAY_BUFFER, as the glTF spec asks (the Khronos validator
    hints BUFFER_VIEW_TARGET_MISSING otherwise), and no view serves both."""
    import pygltflib

    wanted: dict[int, set[int]] = {}
    for mesh in gltf.meshes:
        for p in mesh.primitives:
            for name in ("POSITION", "NORMAL", "COLOR_0", "TEXCOORD_0"):
                a = getattr(p.attributes, name)
                if a is not None:
                    wanted.setdefault(gltf.accessors[a].bufferView, set()).add(
                        pygltflib.ARRAY_BUFFER)
            if p.indices is not None:
                wanted.setdefault(gltf.accessors[p.indices].bufferView, set()).add(
                    pygltflib.ELEMENT_ARRAY_BUFFER)
    assert wanted and all(len(t) == 1 for t in wanted.values())
    assert {v: gltf.bufferViews[v].target for v in wanted} == \
        {v: t.pop() for v, t in wanted.items()}


def test_twister_files(twister_state, tmp_path, capsys):
    import ifcopenshell
    import ifcopenshell.geom
    import ifcopenshell.validate
    import pygltflib
    from lxml import etree

    model = zora.load(twister_state)
    t = {int(r["id"]): r for r in csv.DictReader(
        export(twister_state, "csv", tmp_path / "c.csv").open())}
    n = len(t)
    assert n > 5
    # 3dm: each column a named solid with its id, diameter and tilt as user text
    f = rhino3dm.File3dm.Read(str(export(twister_state, "3dm", tmp_path / "c.3dm")))
    assert_valid_3dm(f)
    solids = [o for o in f.Objects if isinstance(o.Geometry, rhino3dm.Extrusion)]
    assert len(solids) == n
    for o in solids:
        user = dict(o.Attributes.GetUserStrings())
        row = t[int(user["id"])]
        assert o.Attributes.Name == f"C{user['id']}" and o.Geometry.IsSolid
        assert float(user["diameter_m"]) == pytest.approx(float(row["diameter"]), abs=1e-4)
        assert float(user["tilt_deg"]) == pytest.approx(float(row["tilt_deg"]), abs=1e-3)
    colours = {layer.Name: layer.Color for layer in f.Layers}
    assert len(set(colours.values())) == len(colours)
    # DXF: audit clean, layers as the habitat reader wants them, distinct colours, units
    doc = ezdxf.readfile(export(twister_state, "dxf", tmp_path / "c.dxf"))
    assert not doc.audit().has_errors
    layers = {layer.dxf.name: layer.rgb for layer in doc.layers}
    assert {"SLAB", "OPENING", "JOINT", "PATH", "COLUMNS", "BEARING"} <= set(layers)
    assert len({layers[k] for k in ("SLAB", "OPENING", "JOINT", "PATH")}) == 4
    assert doc.header["$INSUNITS"] == 6 and doc.header["$EXTMAX"][0] > 25
    # OBJ-free: IFC with one slab and a column per column, valid and where the CSV says
    fi = ifcopenshell.open(str(export(twister_state, "ifc", tmp_path / "c.ifc")))
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(fi, logger)
    assert logger.statements == []
    assert len(fi.by_type("IfcSlab")) == 1
    columns = fi.by_type("IfcColumn")
    assert len(columns) == n
    settings = ifcopenshell.geom.settings()
    settings.set(settings.USE_WORLD_COORDS, True)
    for column in columns[:5]:
        row = t[int(column.Tag)]
        v = np.array(ifcopenshell.geom.create_shape(settings, column).geometry.verts)
        v = v.reshape(-1, 3)
        assert v[:, 2].max() == pytest.approx(float(row["top_z"]), abs=0.01)
        foot = np.array([float(row[k]) for k in ("foot_x", "foot_y")])
        low = v[v[:, 2] < 0.01][:, :2].mean(axis=0)
        assert np.linalg.norm(low - foot) < 0.01
        from ifcopenshell.util.element import get_psets

        assert get_psets(column)["ZORA_Column"]["Diameter"] == \
            pytest.approx(float(row["diameter"]), abs=1e-9)
    slab = ifcopenshell.geom.create_shape(settings, fi.by_type("IfcSlab")[0])
    sv = np.array(slab.geometry.verts).reshape(-1, 3)
    assert sv[:, 2].min() == pytest.approx(4.0) and sv[:, 0].max() == pytest.approx(30.0)
    assert_materials(fi, {"IfcSlab": "concrete", "IfcColumn": "concrete"})
    steel = ifcopenshell.open(str(export(twister_state, "ifc", tmp_path / "s.ifc",
                                         "column_material=steel")))
    assert_materials(steel, {"IfcSlab": "concrete", "IfcColumn": "steel"})
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(steel, logger)
    assert logger.statements == []
    # glTF: a node per column
    glb = export(twister_state, "glb", tmp_path / "c.glb")
    scene = trimesh.load_scene(glb)
    assert sum(name.startswith("C") for name in scene.geometry) == n
    assert_buffer_targets(pygltflib.GLTF2().load(str(glb)))
    # SVG plan: every column with its id, a scale bar, parses
    root = etree.parse(str(export(twister_state, "svg", tmp_path / "c.svg"))).getroot()
    text = " ".join(root.itertext())
    assert all(f"C{k} " in text for k in t) and "10 m" in text
    assert root.get("width").endswith("mm")
    del model
    capsys.readouterr()


def test_exported_twister_dxf_reads_back_as_the_same_habitat(twister_state, tmp_path,
                                                              capsys):
    from zora.apps.twister.habitat import read

    model = zora.load(twister_state)
    plan = model.find("habitat").plan()
    dxf = export(twister_state, "dxf", tmp_path / "c.dxf")
    again = read(dxf)
    assert again.area() == pytest.approx(plan.area())
    assert again.height == pytest.approx(plan.height)
    assert len(again.openings) == len(plan.openings)
    assert len(again.joints) == len(plan.joints)
    assert [p.width for p in again.paths] == [p.width for p in plan.paths]
    for a, b in zip(again.paths, plan.paths, strict=True):
        assert np.allclose(a.centreline, b.centreline)
    capsys.readouterr()


@pytest.mark.parametrize(("units", "scale"), [(ezdxf.units.MM, 1000.0), (ezdxf.units.CM, 100.0),
                                              (ezdxf.units.M, 1.0), (ezdxf.units.IN, 1 / 0.0254),
                                              (ezdxf.units.FT, 1 / 0.3048)])
def test_dxf_habitats_in_any_unit(tmp_path, units, scale):
    from zora.apps.twister.habitat import read

    doc = ezdxf.new()
    doc.units = units
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0), (20 * scale, 0), (20 * scale, 12 * scale), (0, 12 * scale)],
                       close=True, dxfattribs={"layer": "SLAB"})
    msp.add_lwpolyline([(5 * scale, 5 * scale), (7 * scale, 5 * scale), (7 * scale, 7 * scale),
                        (5 * scale, 7 * scale)], close=True, dxfattribs={"layer": "OPENING"})
    path = tmp_path / "plan.dxf"
    doc.saveas(path)
    plan = read(path)
    assert plan.area() == pytest.approx(20 * 12 - 4)
    assert plan.notes == []


def test_a_dxf_habitat_of_arcs_circles_and_blocks_is_read_as_drawn(tmp_path):
    """A plan as an architect draws it: the slab's short sides are arcs (polyline
    bulges), one opening is a circle, another sits in a block referenced on layer
    OPENING (its polyline on layer 0), a path is an arc, and a text on layer PATH is
    skipped with a note. Areas against the circle's and the segments' formulas."""
    from zora.apps.twister.habitat import DXF_CHORD, read

    doc = ezdxf.new()
    doc.units = ezdxf.units.M
    msp = doc.modelspace()
    # 40 x 20 m, the two short sides bulging out by half circles of radius 10 m
    msp.add_lwpolyline([(0, 0, 0, 0, 0), (40, 0, 0, 0, 1), (40, 20, 0, 0, 0),
                        (0, 20, 0, 0, 1)], format="xyseb", close=True,
                       dxfattribs={"layer": "SLAB"})
    msp.add_circle((10, 10), 2.0, dxfattribs={"layer": "OPENING"})
    block = doc.blocks.new("LIGHTWELL")
    block.add_lwpolyline([(0, 0), (4, 0), (4, 3), (0, 3)], close=True)  # layer 0
    msp.add_blockref("LIGHTWELL", (25, 8), dxfattribs={"layer": "OPENING", "rotation": 90})
    msp.add_arc((20, -30), 40.0, 60, 120, dxfattribs={"layer": "PATH"})
    msp.add_text("cycle path", dxfattribs={"layer": "PATH"})
    path = tmp_path / "plan.dxf"
    doc.saveas(path)
    plan = read(path)
    slab = 40 * 20 + math.pi * 10**2
    assert plan.area() == pytest.approx(slab - math.pi * 2**2 - 12, rel=2e-3)
    assert len(plan.openings) == 2
    well = next(o for o in plan.openings if len(o) == 4)
    # turned 90 degrees about its insertion point: x in 22..25, y in 8..12
    assert well.min(axis=0) == pytest.approx([22, 8]) and well.max(axis=0) == \
        pytest.approx([25, 12])
    circle = next(o for o in plan.openings if len(o) > 4)
    r = np.linalg.norm(circle - [10, 10], axis=1)
    assert np.abs(r - 2.0).max() <= DXF_CHORD and len(circle) > 20
    (arc,) = plan.paths
    d = np.linalg.norm(arc.centreline - [20, -30], axis=1)
    assert np.abs(d - 40.0).max() <= DXF_CHORD and len(arc.centreline) > 10
    assert plan.notes == [f"{path}: layer PATH: 1 TEXT skipped (a habitat is read from "
                          f"polylines, lines, arcs, circles, ellipses and splines)"]


def test_a_dxf_habitat_without_units_is_read_as_metres_with_a_note(tmp_path, capsys):
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 0
    doc.modelspace().add_lwpolyline([(0, 0), (20, 0), (20, 12), (0, 12)], close=True,
                                    dxfattribs={"layer": "SLAB"})
    path = tmp_path / "plan.dxf"
    doc.saveas(path)
    assert main(["run", "twister", "--habitat", str(path), "--steps", "2", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "states no units" in err and "read as metres" in err


def test_files_get_the_mode_the_umask_gives_and_keep_an_existing_mode(pavilion_state,
                                                                      tmp_path, capsys):
    old = os.umask(0o022)
    try:
        fresh = export(pavilion_state, "cutlist", tmp_path / "a.csv")
        assert stat.S_IMODE(fresh.stat().st_mode) == 0o644
        kept = tmp_path / "b.csv"
        kept.write_text("x")
        kept.chmod(0o640)
        export(pavilion_state, "cutlist", kept)
        assert stat.S_IMODE(kept.stat().st_mode) == 0o640
        zora.save(zora.load(pavilion_state), tmp_path / "s.xml")
        assert stat.S_IMODE((tmp_path / "s.xml").stat().st_mode) == 0o644
    finally:
        os.umask(old)
    capsys.readouterr()


def test_frames_of_a_twister_are_refused_in_one_line(twister_state, tmp_path, capsys):
    out = tmp_path / "frames.dxf"
    assert main(["export", str(twister_state), "--to", "frames-dxf", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "does not apply to model 'twister'" in err and err.count("\n") == 1
    assert not out.exists()


def test_three_js_scene_for_design_explorer(pavilion_state, tmp_path, capsys):
    data = json.loads(export(pavilion_state, "threejs", tmp_path / "m.json").read_text())
    assert data["metadata"]["type"] == "Object" and data["object"]["type"] == "Scene"
    geometry = {g["uuid"]: g for g in data["geometries"]}
    materials = {m["uuid"] for m in data["materials"]}
    mesh = next(c for c in data["object"]["children"] if c["type"] == "Mesh")
    g = geometry[mesh["geometry"]]["data"]
    n = len(g["attributes"]["position"]["array"]) // 3
    index = np.array(g["index"]["array"])
    assert mesh["material"] in materials and index.max() < n
    faces = zora.load(pavilion_state).find("mesher").mesh_geometry()[1]
    assert len(index) == 3 * 2 * len(faces)
    capsys.readouterr()


def test_twister_obj_has_a_closed_solid_per_column(twister_state, tmp_path, capsys):
    rows = list(csv.DictReader(export(twister_state, "csv", tmp_path / "c.csv").open()))
    scene = trimesh.load_scene(export(twister_state, "obj", tmp_path / "c.obj"),
                               split_objects=True, process=False)
    columns = {name: mesh for name, mesh in scene.geometry.items() if name.startswith("C")}
    assert set(columns) == {f"C{r['id']}" for r in rows}
    for r in rows:
        mesh = columns[f"C{r['id']}"]
        assert mesh.is_watertight and mesh.volume > 0
        height = float(r["top_z"]) - float(r["foot_z"])
        tilt = math.radians(float(r["tilt_deg"]))
        expected = math.pi * (float(r["diameter"]) / 2) ** 2 * height / math.cos(tilt)
        assert mesh.volume == pytest.approx(expected, rel=0.02)  # a 32-gon of the circle
    assert scene.geometry["slab"].is_watertight and scene.geometry["slab"].volume > 0
    capsys.readouterr()
