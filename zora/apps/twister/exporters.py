"""Exports of a settled Twister: the column table, CAD drawings, a plan to print, BIM.

CAD layers (DXF and 3DM alike): SLAB, OPENING, JOINT and PATH, named as the habitat
reader wants them, so an exported DXF reads back as the same habitat (the slab at its
height as the polyline's elevation, each path as a polyline of its width); COLUMN_AXES,
COLUMNS (the column's circle at foot and top), BEARING (bearing circles) and COLUMN_IDS.
Every column is named ``C<id>`` (the id of the CSV), in 3DM with its id, diameter and
tilt as user text and its body as a solid cylinder.
"""

from __future__ import annotations

import csv
import io
import math
import os
from typing import Any
from xml.sax.saxutils import escape

import numpy as np

from zora.apps.twister.metrics import column_table
from zora.io.atomic import write_text_atomic
from zora.io.exporters import Option, register_exporter
from zora.io.exporters.rhinofile import RHINO_OPTION
from zora.io.geometry import Layer, Mesh

COLORS = {"SLAB": (90, 90, 90), "OPENING": (214, 39, 40), "JOINT": (255, 127, 14),
          "PATH": (44, 160, 44), "COLUMN_AXES": (31, 119, 180), "COLUMNS": (23, 80, 140),
          "BEARING": (148, 103, 189), "COLUMN_IDS": (0, 0, 0)}
SLAB_THICKNESS = Option("slab_thickness", float, 0.3, "thickness of the slab", 0.01, 10.0,
                        unit="m")
COLUMN_MATERIAL = Option("column_material", str, "concrete", "the columns' material (IFC)",
                         choices=("concrete", "steel", "wood"))


def is_twister(model: Any) -> bool:
    """Whether ``model`` is a Twister (has a swarm and a habitat)."""
    return model.find("swarm") is not None and model.find("habitat") is not None


def column_name(uid: int) -> str:
    """The name a column has in every file: ``C<id>``."""
    return f"C{int(uid)}"


def column_attributes(t: dict[str, np.ndarray], k: int) -> dict[str, str]:
    """A column's user text: id, diameter (m), tilt (deg), bearing radius (m), ends."""
    return {"id": str(int(t["id"][k])), "diameter_m": f"{t['diameter'][k]:.4f}",
            "tilt_deg": f"{t['tilt_deg'][k]:.3f}",
            "bearing_radius_m": f"{t['bearing_radius'][k]:.4f}",
            "foot": " ".join(f"{x:.4f}" for x in t["foot"][k]),
            "top": " ".join(f"{x:.4f}" for x in t["top"][k])}


def write_columns_csv(model: Any, path: str | os.PathLike[str]) -> None:
    """One row per column: id,top_x,top_y,top_z,foot_x,foot_y,foot_z,diameter,tilt_deg,
    bearing_radius (metres and degrees)."""
    t = column_table(model)
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["id", "top_x", "top_y", "top_z", "foot_x", "foot_y", "foot_z", "diameter",
                "tilt_deg", "bearing_radius"])
    for k in range(len(t["id"])):
        w.writerow([int(t["id"][k]), *(repr(float(x)) for x in t["top"][k]),
                    *(repr(float(x)) for x in t["foot"][k]), repr(float(t["diameter"][k])),
                    repr(float(t["tilt_deg"][k])), repr(float(t["bearing_radius"][k]))])
    write_text_atomic(path, out.getvalue())


def _plan(model: Any):
    return model.find("habitat").plan()


def _circle(centre: np.ndarray, radius: float, axis: np.ndarray, n: int = 32) -> np.ndarray:
    """Points (n, 3) of a circle round ``centre`` square to ``axis``."""
    z = axis / np.linalg.norm(axis)
    x = np.cross(z, (0.0, 1.0, 0.0) if abs(z[1]) < 0.9 else (1.0, 0.0, 0.0))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return centre + radius * (np.cos(a)[:, None] * x + np.sin(a)[:, None] * y)


def cylinder_mesh(foot: np.ndarray, top: np.ndarray, radius: float, n: int = 32) -> tuple[
        np.ndarray, list[tuple[int, ...]]]:
    """A closed, outward-facing cylinder from ``foot`` to ``top`` (m) as a polygon mesh."""
    axis = top - foot
    ring0, ring1 = _circle(foot, radius, axis, n), _circle(top, radius, axis, n)
    v = np.vstack([ring0, ring1])
    sides = [(k, (k + 1) % n, n + (k + 1) % n, n + k) for k in range(n)]
    faces = [*sides, tuple(range(n - 1, -1, -1)), tuple(range(n, 2 * n))]
    return v, faces


def write_columns_dxf(model: Any, path: str | os.PathLike[str]) -> None:
    """The plan and the columns in metres, by layer (see the module's docstring)."""
    from zora.io.exporters.dxffile import add_layer, new_drawing, save_drawing

    t = column_table(model)
    plan = _plan(model)
    doc = new_drawing()
    msp = doc.modelspace()
    for name, rgb in COLORS.items():
        add_layer(doc, name, rgb)
    for k in range(len(t["id"])):
        top, foot, d = t["top"][k], t["foot"][k], float(t["diameter"][k])
        msp.add_line(foot.tolist(), top.tolist(), dxfattribs={"layer": "COLUMN_AXES"})
        for p in (foot, top):
            msp.add_circle((p[0], p[1]), d / 2, dxfattribs={"layer": "COLUMNS",
                                                            "elevation": float(p[2])})
        msp.add_circle((top[0], top[1]), float(t["bearing_radius"][k]),
                       dxfattribs={"layer": "BEARING", "elevation": float(top[2])})
        msp.add_text(column_name(t["id"][k]), height=max(d, 0.2),
                     dxfattribs={"layer": "COLUMN_IDS"}).set_placement(
            (top[0] + d, top[1] + d, top[2]))
    z = float(plan.height)
    msp.add_lwpolyline(plan.outline.tolist(), close=True,
                       dxfattribs={"layer": "SLAB", "elevation": z})
    for o in plan.openings:
        msp.add_lwpolyline(o.tolist(), close=True, dxfattribs={"layer": "OPENING",
                                                               "elevation": z})
    for j in plan.joints:
        msp.add_lwpolyline(j.tolist(), dxfattribs={"layer": "JOINT", "elevation": z})
    for p in plan.paths:
        msp.add_lwpolyline(p.centreline.tolist(), dxfattribs={"layer": "PATH",
                                                              "const_width": p.width})
    save_drawing(doc, path)


def write_columns_3dm(model: Any, path: str | os.PathLike[str], rhino: int = 8) -> None:
    """The same layers as the DXF, for Rhino; each column also a named solid cylinder
    (an extrusion) on COLUMNS with its id, diameter and tilt as user text."""
    import rhino3dm

    from zora.io.exporters.rhinofile import add_layer, attributes, new_file, save_file

    t = column_table(model)
    plan = _plan(model)
    f = new_file()
    index = {name: add_layer(f, name, rgb) for name, rgb in COLORS.items()}

    def polyline(points: np.ndarray, name: str, closed: bool, user: dict | None = None) -> None:
        pts = points.tolist() + (points[:1].tolist() if closed else [])
        curve = rhino3dm.PolylineCurve([rhino3dm.Point3d(*p) for p in pts])
        f.Objects.AddCurve(curve, attributes(index[name], user=user))

    for k in range(len(t["id"])):
        top, foot, d = t["top"][k], t["foot"][k], float(t["diameter"][k])
        name, user = column_name(t["id"][k]), column_attributes(t, k)
        axis = top - foot
        plane = rhino3dm.Plane(rhino3dm.Point3d(*foot), rhino3dm.Vector3d(*axis))
        base = rhino3dm.Circle(d / 2)
        base.Plane = plane
        cylinder = rhino3dm.Cylinder(base, float(np.linalg.norm(axis)))
        solid = rhino3dm.Extrusion.CreateCylinderExtrusion(cylinder, True, True)
        f.Objects.AddExtrusion(solid, attributes(index["COLUMNS"], name, user))
        f.Objects.AddLine(rhino3dm.Point3d(*foot), rhino3dm.Point3d(*top),
                          attributes(index["COLUMN_AXES"], name, user))
        f.Objects.AddCircle(rhino3dm.Circle(rhino3dm.Point3d(*top),
                                            float(t["bearing_radius"][k])),
                            attributes(index["BEARING"], name, user))
    z = plan.height
    polyline(np.column_stack([plan.outline, np.full(len(plan.outline), z)]), "SLAB", True,
             {"height_m": f"{z:g}"})
    for o in plan.openings:
        polyline(np.column_stack([o, np.full(len(o), z)]), "OPENING", True)
    for j in plan.joints:
        polyline(np.column_stack([j, np.full(len(j), z)]), "JOINT", False)
    for p in plan.paths:
        polyline(np.column_stack([p.centreline, np.zeros(len(p.centreline))]), "PATH", False,
                 {"width_m": f"{p.width:g}"})
    save_file(f, path, rhino)


def column_layers(model: Any, slab_thickness: float = 0.3) -> list[Layer]:
    """Layers SLAB (a closed slab solid with its openings cut, triangulated) and COLUMNS
    (a named cylinder per column), for mesh formats."""
    import shapely
    from shapely.geometry import Polygon

    t = column_table(model)
    plan = _plan(model)
    cols = Layer("COLUMNS", color=COLORS["COLUMNS"])
    for k in range(len(t["id"])):
        v, faces = cylinder_mesh(t["foot"][k], t["top"][k], float(t["diameter"][k]) / 2)
        cols.meshes.append(Mesh(v, faces, column_name(t["id"][k]), column_attributes(t, k)))
    slab = Layer("SLAB", color=COLORS["SLAB"])
    poly = Polygon(plan.outline, [o for o in plan.openings])
    tris = list(shapely.constrained_delaunay_triangles(poly).geoms)
    z0, z1 = plan.height, plan.height + slab_thickness
    verts: list[list[float]] = []
    index: dict[tuple[float, float, float], int] = {}  # shared corners: a closed solid

    def at(x: float, y: float, z: float) -> int:
        key = (float(x), float(y), float(z))
        if key not in index:
            index[key] = len(verts)
            verts.append(list(key))
        return index[key]

    faces: list[tuple[int, ...]] = []
    for tri in tris:
        ring = shapely.geometry.polygon.orient(tri, 1.0).exterior.coords[:3]
        faces.append(tuple(at(x, y, z1) for x, y in ring))
        faces.append(tuple(at(x, y, z0) for x, y in ring[::-1]))
    outline, holes = _slab_rings(plan)
    for ring in [outline, *holes]:
        for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
            faces.append((at(*a, z0), at(*b, z0), at(*b, z1), at(*a, z1)))
    slab.meshes.append(Mesh(np.array(verts), faces, "slab", {"thickness_m": f"{slab_thickness}"}))
    return [slab, cols]


def _signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _slab_rings(plan: Any) -> tuple[np.ndarray, list[np.ndarray]]:
    """The slab's outline counter-clockwise and its openings clockwise, seen from above
    (the orientation solids and IFC profiles want)."""
    outline = np.asarray(plan.outline, float)
    if _signed_area(outline) < 0:
        outline = outline[::-1]
    holes = [np.asarray(o, float) for o in plan.openings]
    return outline, [h if _signed_area(h) < 0 else h[::-1] for h in holes]


def write_columns_glb(model: Any, path: str | os.PathLike[str],
                      slab_thickness: float = 0.3) -> None:
    """The slab and every column (a node named ``C<id>``) as glTF binary."""
    from zora.io.exporters.glbfile import write_glb_layers

    write_glb_layers(column_layers(model, slab_thickness), path)


def write_columns_ifc(model: Any, path: str | os.PathLike[str],
                      slab_thickness: float = 0.3, column_material: str = "concrete") -> None:
    """IFC 4: the slab as one concrete ``IfcSlab`` (its outline extruded, openings as
    voids), an ``IfcColumn`` of ``column_material`` per column (a circular profile along
    its tilted axis), the column's id, diameter, tilt and bearing radius in the property
    set ``ZORA_Column``."""
    from zora.io.exporters.ifcfile import IfcModel, placement

    t = column_table(model)
    plan = _plan(model)
    ifc = IfcModel(model.name, "Groningen Twister")
    outline, holes = _slab_rings(plan)
    slab = ifc.extruded("IfcSlab", "slab", ifc.polygon(outline, holes), slab_thickness,
                        placement((0.0, 0.0, plan.height)), "concrete", predefined="FLOOR")
    ifc.properties(slab, "Pset_SlabCommon", {"LoadBearing": True})
    for k in range(len(t["id"])):
        top, foot, d = t["top"][k], t["foot"][k], float(t["diameter"][k])
        name = column_name(t["id"][k])
        column = ifc.extruded("IfcColumn", name, ifc.circle(d / 2, name),
                              float(np.linalg.norm(top - foot)), placement(foot, top - foot),
                              column_material, tag=str(int(t["id"][k])), predefined="COLUMN")
        ifc.properties(column, "Pset_ColumnCommon", {"LoadBearing": True,
                                                     "Reference": name})
        ifc.properties(column, "ZORA_Column", {
            "Id": int(t["id"][k]), "Diameter": d, "TiltDeg": float(t["tilt_deg"][k]),
            "BearingRadius": float(t["bearing_radius"][k])})
    ifc.write(path)


def write_plan_svg(model: Any, path: str | os.PathLike[str], scale: float = 200.0) -> None:
    """The plan to print, at 1:``scale`` (millimetres on paper): slab, openings, joints,
    paths at their width, bearing circles, columns with their ids and diameters, a scale
    bar and a legend."""
    t = column_table(model)
    plan = _plan(model)
    x0, y0, x1, y1 = plan.bounds()
    for p in plan.paths:  # paths may run past the slab
        half = p.width / 2
        x0, y0 = min(x0, p.centreline[:, 0].min() - half), min(y0, p.centreline[:, 1].min() - half)
        x1, y1 = max(x1, p.centreline[:, 0].max() + half), max(y1, p.centreline[:, 1].max() + half)
    pad, legend = 3.0, 9.0  # metres round the plan, and below it for the legend
    X0, Y1 = x0 - pad, y1 + pad
    W, H = (x1 - x0) + 2 * pad, (y1 - y0) + 2 * pad + legend
    mm = 1000.0 / scale  # paper millimetres per metre

    def pt(x: float, y: float) -> str:
        return f"{(x - X0) * mm:.2f},{(Y1 - y) * mm:.2f}"

    def poly(points: np.ndarray, closed: bool) -> str:
        d = "M" + " L".join(pt(x, y) for x, y in points)
        return d + (" Z" if closed else "")

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W * mm:.1f}mm" '
           f'height="{H * mm:.1f}mm" viewBox="0 0 {W * mm:.1f} {H * mm:.1f}">',
           f"<title>{escape(model.name)}: {len(t['id'])} columns, 1:{scale:g}</title>",
           "<style>text{font-family:sans-serif}"
           ".slab{fill:#eeeeee;stroke:#333;stroke-width:0.5;fill-rule:evenodd}"
           ".joint{fill:none;stroke:#ff7f0e;stroke-width:0.4;stroke-dasharray:3 1.5}"
           ".path{fill:none;stroke:#2ca02c;stroke-opacity:0.25;stroke-linecap:round}"
           ".axis{fill:none;stroke:#2ca02c;stroke-width:0.25;stroke-dasharray:1 1}"
           ".bearing{fill:none;stroke:#9467bd;stroke-width:0.15}"
           ".column{fill:#17508c;stroke:none}.foot{fill:none;stroke:#17508c;stroke-width:0.2}"
           ".id{font-size:1.6px;fill:#000}</style>"]
    rings = [plan.outline, *plan.openings]
    out.append(f'<path class="slab" d="{" ".join(poly(r, True) for r in rings)}"/>')
    for p in plan.paths:
        out.append(f'<path class="path" stroke-width="{p.width * mm:.2f}" '
                   f'd="{poly(p.centreline, False)}"/>')
        out.append(f'<path class="axis" d="{poly(p.centreline, False)}"/>')
    for j in plan.joints:
        out.append(f'<path class="joint" d="{poly(j, False)}"/>')
    for k in range(len(t["id"])):
        (tx, ty, _), (fx, fy, _) = t["top"][k], t["foot"][k]
        r = float(t["diameter"][k]) / 2
        out.append(f'<circle class="bearing" cx="{(tx - X0) * mm:.2f}" cy="{(Y1 - ty) * mm:.2f}"'
                   f' r="{t["bearing_radius"][k] * mm:.2f}"/>')
        out.append(f'<circle class="foot" cx="{(fx - X0) * mm:.2f}" cy="{(Y1 - fy) * mm:.2f}" '
                   f'r="{r * mm:.2f}"/>')
        out.append(f'<circle class="column" cx="{(tx - X0) * mm:.2f}" cy="{(Y1 - ty) * mm:.2f}"'
                   f' r="{r * mm:.2f}"/>')
        label = f"{column_name(t['id'][k])} \u00d8{t['diameter'][k] * 1000:.0f}"
        out.append(f'<text class="id" x="{(tx - X0 + 1.2 * r) * mm:.2f}" '
                   f'y="{(Y1 - ty - 1.2 * r) * mm:.2f}">{escape(label)}</text>')
    # scale bar: 10 m in 1 m steps, and a legend
    bx, by = x0, y0 - pad - 2.0
    for i in range(10):
        fill = "#000" if i % 2 == 0 else "#fff"
        out.append(f'<rect x="{(bx + i - X0) * mm:.2f}" y="{(Y1 - by) * mm:.2f}" '
                   f'width="{mm:.2f}" height="{0.4 * mm:.2f}" fill="{fill}" stroke="#000" '
                   'stroke-width="0.2"/>')
    out.append(f'<text x="{(bx - X0) * mm:.2f}" y="{(Y1 - by + 1.2) * mm:.2f}" '
               f'font-size="3">0</text>')
    out.append(f'<text x="{(bx + 10 - X0) * mm:.2f}" y="{(Y1 - by + 1.2) * mm:.2f}" '
               f'font-size="3">10 m   (1:{scale:g} on paper)</text>')
    keys = [("slab", "#eeeeee", "#333"), ("opening", "#ffffff", "#333"),
            ("path (its width)", "#cde8cd", "none"), ("expansion joint", "none", "#ff7f0e"),
            ("bearing circle", "none", "#9467bd"), ("column top (id, diameter mm)", "#17508c",
                                                     "none"), ("column foot", "none", "#17508c")]
    for i, (text, fill, stroke) in enumerate(keys):
        lx = bx + 16 + (i % 4) * 16
        ly = by + (i // 4) * -2.2
        out.append(f'<rect x="{(lx - X0) * mm:.2f}" y="{(Y1 - ly) * mm:.2f}" '
                   f'width="{1.2 * mm:.2f}" height="{0.8 * mm:.2f}" fill="{fill}" '
                   f'stroke="{stroke}" stroke-width="0.3"/>')
        out.append(f'<text x="{(lx + 1.6 - X0) * mm:.2f}" y="{(Y1 - ly + 0.7) * mm:.2f}" '
                   f'font-size="3">{escape(text)}</text>')
    out.append("</svg>")
    write_text_atomic(path, "\n".join(out) + "\n")


def write_columns_vrml(model: Any, path: str | os.PathLike[str]) -> None:
    """VRML97, as the paper exported it: each column a cylinder along its axis, the slab."""
    t = column_table(model)
    plan = _plan(model)
    out = ["#VRML V2.0 utf8", "# Groningen Twister columns, metres"]
    for k in range(len(t["id"])):
        top, foot, d = t["top"][k], t["foot"][k], t["diameter"][k]
        mid = ((top + foot) / 2).tolist()
        axis = top - foot
        length = float(np.linalg.norm(axis))
        # VRML cylinders stand along y: rotate y onto the axis
        y = np.array([0.0, 1.0, 0.0])
        u = axis / length
        rot = np.cross(y, u)
        s = float(np.linalg.norm(rot))
        angle = math.atan2(s, float(y @ u))
        rot = (rot / s if s > 1e-12 else np.array([1.0, 0.0, 0.0])).tolist()
        d = float(d)
        out.append(f"DEF {column_name(t['id'][k])} Transform {{ translation {mid[0]!r} "
                   f"{mid[1]!r} {mid[2]!r} rotation "
                   f"{rot[0]!r} {rot[1]!r} {rot[2]!r} {angle!r} children Shape {{ appearance "
                   f"Appearance {{ material Material {{ diffuseColor 0.8 0.8 0.75 }} }} "
                   f"geometry Cylinder {{ radius {d / 2!r} height {length!r} }} }} }}")
    z = plan.height
    pts = ", ".join(f"{x!r} {y!r} {z!r}" for x, y in plan.outline.tolist())
    index = ", ".join(str(i) for i in range(len(plan.outline)))
    out.append("Shape { appearance Appearance { material Material { transparency 0.6 } } "
               f"geometry IndexedFaceSet {{ solid FALSE coord Coordinate {{ point [ {pts} ] }} "
               f"coordIndex [ {index}, -1 ] }} }}")
    write_text_atomic(path, "\n".join(out) + "\n")


register_exporter("csv", write_columns_csv, "Twister: one row per column", applies=is_twister)
register_exporter("dxf", write_columns_dxf, "Twister: plan, column axes and circles by layer",
                  applies=is_twister)
register_exporter("3dm", write_columns_3dm, "Twister: plan, columns as named solids",
                  applies=is_twister, options=(RHINO_OPTION,))
register_exporter("vrml", write_columns_vrml, "Twister: columns as cylinders",
                  applies=is_twister)
register_exporter("glb", write_columns_glb, "Twister: the slab and columns, for the web",
                  applies=is_twister, options=(SLAB_THICKNESS,))
register_exporter("ifc", write_columns_ifc, "Twister: a concrete IfcSlab, an IfcColumn per column",
                  applies=is_twister, options=(SLAB_THICKNESS, COLUMN_MATERIAL))
register_exporter("svg", write_plan_svg, "Twister: the plan to print (SVG, 1:200)",
                  applies=is_twister, suffix=".svg",
                  options=(Option("scale", float, 200.0, "drawing scale 1:N", 1.0, 100000.0),))


def write_columns_threejs(model: Any, path: str | os.PathLike[str],
                          slab_thickness: float = 0.3) -> None:
    """The slab and the columns as a three.js JSON scene."""
    from zora.io.exporters.threejsfile import write_threejs_layers

    write_threejs_layers(column_layers(model, slab_thickness), path, model.name)


register_exporter("threejs", write_columns_threejs, "Twister: slab and columns, three.js",
                  applies=is_twister, suffix=".json", options=(SLAB_THICKNESS,))


def write_columns_obj(model: Any, path: str | os.PathLike[str],
                      slab_thickness: float = 0.3) -> None:
    """The slab and the columns as closed solids, one OBJ group per column (``C<id>``)."""
    from zora.io.exporters.objfile import write_obj_layers

    write_obj_layers(column_layers(model, slab_thickness), path, f"zora {model.name}")


register_exporter("obj", write_columns_obj, "Twister: slab and columns, a group each",
                  applies=is_twister, options=(SLAB_THICKNESS,))
