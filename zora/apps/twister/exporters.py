"""Exports of a settled Twister: the column table, and axes and circles for CAD."""

from __future__ import annotations

import csv
import io
import math
import os
from typing import Any

import numpy as np

from zora.apps.twister.metrics import column_table
from zora.io.atomic import atomic_path, write_text_atomic
from zora.io.exporters import register_exporter


def is_twister(model: Any) -> bool:
    return model.find("swarm") is not None and model.find("habitat") is not None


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


def _circle(centre: np.ndarray, radius: float, z: float, n: int = 48) -> np.ndarray:
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a),
                     np.full(n, z)], axis=1)


def write_columns_dxf(model: Any, path: str | os.PathLike[str]) -> None:
    """Layers COLUMN_AXES (3D lines), COLUMNS (circles of the diameter at the foot and
    top), BEARING (bearing circles at slab height), SLAB, OPENINGS, JOINTS, PATHS."""
    import ezdxf

    t = column_table(model)
    plan = _plan(model)
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    msp = doc.modelspace()
    for name in ("COLUMN_AXES", "COLUMNS", "BEARING", "SLAB", "OPENINGS", "JOINTS", "PATHS"):
        doc.layers.add(name)
    for k in range(len(t["id"])):
        top, foot, d = t["top"][k], t["foot"][k], t["diameter"][k]
        msp.add_line(foot.tolist(), top.tolist(), dxfattribs={"layer": "COLUMN_AXES"})
        for p in (foot, top):
            msp.add_circle(p.tolist(), d / 2, dxfattribs={"layer": "COLUMNS", "elevation": p[2]})
        msp.add_circle(top.tolist(), float(t["bearing_radius"][k]),
                       dxfattribs={"layer": "BEARING"})
    z = plan.height
    msp.add_polyline3d([(*p, z) for p in plan.outline.tolist()], close=True,
                       dxfattribs={"layer": "SLAB"})
    for o in plan.openings:
        msp.add_polyline3d([(*p, z) for p in o.tolist()], close=True,
                           dxfattribs={"layer": "OPENINGS"})
    for j in plan.joints:
        msp.add_polyline3d([(*p, z) for p in j.tolist()], dxfattribs={"layer": "JOINTS"})
    for p in plan.paths:
        msp.add_polyline3d([(*q, 0.0) for q in p.centreline.tolist()],
                           dxfattribs={"layer": "PATHS"})
    with atomic_path(path) as tmp:
        doc.saveas(tmp)


def write_columns_3dm(model: Any, path: str | os.PathLike[str]) -> None:
    """The same layers as the DXF, for Rhino."""
    import rhino3dm

    t = column_table(model)
    plan = _plan(model)
    f = rhino3dm.File3dm()
    f.Settings.ModelUnitSystem = rhino3dm.UnitSystem.Meters
    index = {}
    for name in ("COLUMN_AXES", "COLUMNS", "BEARING", "SLAB", "OPENINGS", "JOINTS", "PATHS"):
        layer = rhino3dm.Layer()
        layer.Name = name
        index[name] = f.Layers.Add(layer)

    def attrs(name: str) -> Any:
        a = rhino3dm.ObjectAttributes()
        a.LayerIndex = index[name]
        return a

    def polyline(points: np.ndarray, name: str, closed: bool) -> None:
        pts = points.tolist() + (points[:1].tolist() if closed else [])
        curve = rhino3dm.PolylineCurve([rhino3dm.Point3d(*p) for p in pts])
        f.Objects.AddCurve(curve, attrs(name))

    for k in range(len(t["id"])):
        top, foot, d = t["top"][k], t["foot"][k], t["diameter"][k]
        f.Objects.AddLine(rhino3dm.Point3d(*foot), rhino3dm.Point3d(*top), attrs("COLUMN_AXES"))
        for p in (foot, top):
            f.Objects.AddCircle(rhino3dm.Circle(rhino3dm.Point3d(*p), d / 2), attrs("COLUMNS"))
        f.Objects.AddCircle(rhino3dm.Circle(rhino3dm.Point3d(*top),
                                            float(t["bearing_radius"][k])), attrs("BEARING"))
    z = plan.height
    polyline(np.column_stack([plan.outline, np.full(len(plan.outline), z)]), "SLAB", True)
    for o in plan.openings:
        polyline(np.column_stack([o, np.full(len(o), z)]), "OPENINGS", True)
    for j in plan.joints:
        polyline(np.column_stack([j, np.full(len(j), z)]), "JOINTS", False)
    for p in plan.paths:
        polyline(np.column_stack([p.centreline, np.zeros(len(p.centreline))]), "PATHS", False)
    with atomic_path(path) as tmp:
        if not f.Write(str(tmp), 8):
            raise OSError(f"{path}: rhino3dm could not write the file")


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
        out.append(f"Transform {{ translation {mid[0]!r} {mid[1]!r} {mid[2]!r} rotation "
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
register_exporter("dxf", write_columns_dxf, "Twister: column axes and circles by layer",
                  applies=is_twister)
register_exporter("3dm", write_columns_3dm, "Twister: column axes and circles by layer",
                  applies=is_twister)
register_exporter("vrml", write_columns_vrml, "Twister: columns as cylinders",
                  applies=is_twister)
