"""The Twister's habitat: a slab outline with openings and joints, and paths on the ground.

Plan coordinates are metres. A habitat comes from a JSON file, a DXF drawing (layers
SLAB, OPENING, JOINT, PATH) or the built-in plan modelled on the Groningen Stadsbalkon.

JSON keys (anything else is rejected)::

    {"slab": {"outline": [[x, y], ...], "height": 5.0},          # required
     "openings": [[[x, y], ...], ...],                          # polygons in the slab
     "joints": [[[x, y], ...], ...],                            # polylines in the slab
     "paths": [{"centreline": [[x, y], ...], "width": 3.0}, ...],  # on the ground
     "columns": {"min_diameter": 0.25, "max_diameter": 0.6, "max_tilt_deg": 10,
                 "bearing_radius_per_diameter": 6.0}}
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Polygon
from shapely.validation import explain_validity

from zora.core.errors import ZoraError
from zora.io.jsonread import read_json as load_json


class HabitatError(ZoraError, ValueError):
    """A habitat file that cannot be used: names the file, the place and the reason."""


COLUMN_KEYS = {"min_diameter": 0.25, "max_diameter": 0.6, "max_tilt_deg": 10.0,
               "bearing_radius_per_diameter": 6.0}


@dataclass
class Path2D:
    """A path on the ground: its centreline (K, 2) and width (m)."""

    centreline: np.ndarray
    width: float

    def outlines(self) -> list[np.ndarray]:
        """The outline (K, 2) of the ground the path takes at its width, ends cut square
        (a ring without its closing point; more than one if the path crosses itself)."""
        from shapely.geometry import LineString

        band = LineString(self.centreline).buffer(self.width / 2, cap_style="flat")
        return [np.asarray(piece.exterior.coords)[:-1, :2]
                for piece in getattr(band, "geoms", [band])]


@dataclass
class Habitat:
    """Slab outline (K, 2) at ``height`` (m), openings, joints, paths and column limits."""

    outline: np.ndarray
    height: float
    openings: list[np.ndarray] = field(default_factory=list)
    joints: list[np.ndarray] = field(default_factory=list)
    paths: list[Path2D] = field(default_factory=list)
    columns: dict[str, float] = field(default_factory=lambda: dict(COLUMN_KEYS))
    notes: list[str] = field(default_factory=list)  # advice from reading it (not saved)

    def to_json(self) -> str:
        """The habitat in the JSON file format (exact floats)."""
        return json.dumps({
            "slab": {"outline": self.outline.tolist(), "height": self.height},
            "openings": [o.tolist() for o in self.openings],
            "joints": [j.tolist() for j in self.joints],
            "paths": [{"centreline": p.centreline.tolist(), "width": p.width}
                      for p in self.paths],
            "columns": self.columns,
        })

    def area(self) -> float:
        """Slab area (m^2) without the openings."""
        return polygon_area(self.outline) - sum(polygon_area(o) for o in self.openings)

    def bounds(self) -> tuple[float, float, float, float]:
        (x0, y0), (x1, y1) = self.outline.min(axis=0), self.outline.max(axis=0)
        return float(x0), float(y0), float(x1), float(y1)

    def on_slab(self, points: np.ndarray) -> np.ndarray:
        """Which plan points (N, 2) lie on the slab (inside the outline, outside openings)."""
        inside = point_in_polygon(points, self.outline)
        for opening in self.openings:
            inside &= ~point_in_polygon(points, opening)
        return inside

    def sample(self, spacing: float) -> np.ndarray:
        """Grid points (m) on the slab, ``spacing`` apart, for area measures."""
        x0, y0, x1, y1 = self.bounds()
        xs = np.arange(x0 + spacing / 2, x1, spacing)
        ys = np.arange(y0 + spacing / 2, y1, spacing)
        grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        return grid[self.on_slab(grid)]


def polygon_area(poly: np.ndarray) -> float:
    """Area (m^2) of a simple polygon (shoelace)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def point_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd test of plan points (N, 2) against a polygon (K, 2)."""
    px, py = points[:, 0:1], points[:, 1:2]
    ax, ay = poly[:, 0], poly[:, 1]
    bx, by = np.roll(ax, -1), np.roll(ay, -1)
    straddle = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
    return ((straddle & (px < x_cross)).sum(axis=1) % 2) == 1


def _segments_cross(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether any edge of polygon a properly crosses any edge of polygon b."""
    def orient(p, q, r):
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))
    a1, a2 = a[:, None], np.roll(a, -1, axis=0)[:, None]
    b1, b2 = b[None], np.roll(b, -1, axis=0)[None]
    return bool(np.any((orient(a1, a2, b1) * orient(a1, a2, b2) < 0)
                       & (orient(b1, b2, a1) * orient(b1, b2, a2) < 0)))


# -- reading --------------------------------------------------------------------------------


def _points(value: Any, where: str, path: str, minimum: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise HabitatError(f"{path}: {where}: expected a list of [x, y] points") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < minimum:
        raise HabitatError(f"{path}: {where}: expected at least {minimum} [x, y] points")
    if not np.isfinite(arr).all():
        raise HabitatError(f"{path}: {where}: coordinates must be finite numbers")
    return arr


def _line(value: Any, where: str, path: str) -> np.ndarray:
    """A polyline of at least two points that has a length (a joint, a path's centreline)."""
    points = _points(value, where, path, 2)
    if not np.any(np.linalg.norm(np.diff(points, axis=0), axis=1) > 0):
        raise HabitatError(f"{path}: {where}: the line has no length (its points all lie at "
                           f"({points[0, 0]:.6g}, {points[0, 1]:.6g}))")
    return points


def _simple(points: np.ndarray, where: str, path: str) -> None:
    """Refuse a polygon whose sides cross or touch each other, naming the place."""
    poly = Polygon(points)
    if poly.is_valid:
        return
    reason = explain_validity(poly)
    at = re.search(r"\[([-0-9.e+]+) ([-0-9.e+]+)\]", reason)
    place = f" at ({float(at[1]):.6g}, {float(at[2]):.6g})" if at else ""
    if "self-intersection" in reason.lower():
        raise HabitatError(f"{path}: {where}: the polygon crosses itself{place}")
    raise HabitatError(f"{path}: {where}: not a simple polygon ({reason.split('[')[0]}"
                       f"{place})")


def _number(value: Any, where: str, path: str, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or \
            not math.isfinite(value):
        raise HabitatError(f"{path}: {where}: expected a number, got {value!r}")
    if not low <= value <= high:
        raise HabitatError(f"{path}: {where}: {value} is outside {low}..{high}")
    return float(value)


def _only(obj: Any, keys: set[str], where: str, path: str) -> dict:
    if not isinstance(obj, dict):
        raise HabitatError(f"{path}: {where}: expected an object")
    unknown = sorted(set(obj) - keys)
    if unknown:
        raise HabitatError(f"{path}: {where}: unknown key {unknown[0]!r} "
                           f"(allowed: {', '.join(sorted(keys))})")
    return obj


def from_dict(data: Any, path: str = "<habitat>") -> Habitat:
    """Build and check a habitat from the JSON structure."""
    top = _only(data, {"slab", "openings", "joints", "paths", "columns"}, "habitat", path)
    if "slab" not in top:
        raise HabitatError(f"{path}: habitat: 'slab' is required")
    slab = _only(top["slab"], {"outline", "height"}, "slab", path)
    if "outline" not in slab or "height" not in slab:
        raise HabitatError(f"{path}: slab: 'outline' and 'height' are required")
    outline = _points(slab["outline"], "slab.outline", path, 3)
    height = _number(slab["height"], "slab.height", path, 0.5, 100.0)
    if polygon_area(outline) <= 0:
        raise HabitatError(f"{path}: slab.outline: the polygon has no area")
    _simple(outline, "slab.outline", path)
    openings = [_points(o, f"openings[{i}]", path, 3)
                for i, o in enumerate(_list(top.get("openings", []), "openings", path))]
    for i, opening in enumerate(openings):
        _simple(opening, f"openings[{i}]", path)
        if not point_in_polygon(opening, outline).all() or _segments_cross(opening, outline):
            raise HabitatError(f"{path}: openings[{i}]: must lie inside the slab outline")
        for j in range(i):
            if _segments_cross(opening, openings[j]) or \
                    point_in_polygon(opening[:1], openings[j]).all():
                raise HabitatError(f"{path}: openings[{i}]: overlaps openings[{j}]")
    joints = [_line(j, f"joints[{i}]", path)
              for i, j in enumerate(_list(top.get("joints", []), "joints", path))]
    paths = []
    for i, p in enumerate(_list(top.get("paths", []), "paths", path)):
        p = _only(p, {"centreline", "width"}, f"paths[{i}]", path)
        if "centreline" not in p or "width" not in p:
            raise HabitatError(f"{path}: paths[{i}]: 'centreline' and 'width' are required")
        paths.append(Path2D(_line(p["centreline"], f"paths[{i}].centreline", path),
                            _number(p["width"], f"paths[{i}].width", path, 0.1, 50.0)))
    columns = dict(COLUMN_KEYS)
    given = _only(top.get("columns", {}), set(COLUMN_KEYS), "columns", path)
    limits = {"min_diameter": (0.05, 5.0), "max_diameter": (0.05, 5.0),
              "max_tilt_deg": (0.0, 45.0), "bearing_radius_per_diameter": (0.5, 100.0)}
    for key, value in given.items():
        columns[key] = _number(value, f"columns.{key}", path, *limits[key])
    if columns["min_diameter"] > columns["max_diameter"]:
        raise HabitatError(f"{path}: columns: min_diameter exceeds max_diameter")
    habitat = Habitat(outline, height, openings, joints, paths, columns)
    _check_room(habitat, path)
    return habitat


#: the share of the slab a run aims to carry (``metrics.measure``'s targets)
CARRIED_AIM = 0.99


def _check_room(habitat: Habitat, path: str) -> None:
    """Refuse a habitat where no column can stand; note one whose slab cannot be carried
    to ``CARRIED_AIM`` by any columns under its rules."""
    from zora.apps.twister import reach

    room = reach.reach(habitat)
    if room.stand_area <= 0:
        raise HabitatError(f"{path}: no column can stand under the slab: "
                           f"{reach.why_no_room(habitat)}")
    if room.carried_max < CARRIED_AIM and room.uncovered_at is not None:
        x, y = room.uncovered_at
        habitat.notes.append(
            f"{path}: at most {100 * room.carried_max:.1f} % of the slab can be carried "
            f"(the aim is {100 * CARRIED_AIM:g} %): no column may stand near enough to reach "
            f"({x:.3g}, {y:.3g}) under the rules on edges, openings, joints and paths")


def _list(value: Any, where: str, path: str) -> list:
    if not isinstance(value, list):
        raise HabitatError(f"{path}: {where}: expected a list")
    return value


def read_json(path: str | os.PathLike[str]) -> Habitat:
    """A habitat file in the JSON format."""
    return from_dict(load_json(path, HabitatError), str(path))


# $INSUNITS codes a habitat drawing may be in, and metres per drawing unit
DXF_UNITS = {1: ("inches", 0.0254), 2: ("feet", 0.3048), 4: ("millimetres", 0.001),
             5: ("centimetres", 0.01), 6: ("metres", 1.0), 14: ("decimetres", 0.1)}


#: the longest a chord may stray from an arc, circle, ellipse or spline it stands for
#: when a DXF habitat is read (m)
DXF_CHORD = 0.01

#: the DXF entities a habitat's outlines and lines are read from (block references are
#: read through to what they hold)
DXF_CURVES = ("LWPOLYLINE", "POLYLINE", "LINE", "ARC", "CIRCLE", "ELLIPSE", "SPLINE")


def _dxf_entities(entities: Any) -> Any:
    """Every entity of a layout, with each block reference (INSERT) replaced by what its
    block holds, placed, at any depth; an entity of the block on layer 0 takes the
    reference's layer (as CAD programs draw it)."""
    for entity in entities:
        if entity.dxftype() != "INSERT":
            yield entity
            continue
        held = []
        for sub in entity.virtual_entities():
            if sub.dxf.layer == "0":
                sub.dxf.layer = entity.dxf.layer
            held.append(sub)
        yield from _dxf_entities(held)


def _dxf_points(entity: Any, chord: float) -> tuple[list[list[float]], float]:
    """An entity's points in world drawing units (x, y), arcs and curves cut into chords
    at most ``chord`` off (ezdxf's paths, object coordinate systems included; a closed
    shape without its closing point), and its elevation (0 if its z varies)."""
    from ezdxf import path as dxf_path

    curve = dxf_path.make_path(entity)
    points = list(curve.flattening(chord))
    closed = entity.dxftype() in ("CIRCLE", "ELLIPSE") or \
        (entity.dxftype() in ("LWPOLYLINE", "POLYLINE") and entity.is_closed) or \
        (entity.dxftype() == "SPLINE" and entity.closed)
    if closed and len(points) > 1 and points[0].isclose(points[-1]):
        points.pop()
    zs = [p.z for p in points]
    elevation = zs[0] if zs and max(zs) - min(zs) < 1e-9 else 0.0
    return [[float(p.x), float(p.y)] for p in points], elevation


def read_dxf(path: str | os.PathLike[str], path_width: float = 3.0,
             height: float = 5.0) -> Habitat:
    """A habitat from a DXF plan: outlines and lines on layers SLAB, OPENING, JOINT and
    PATH, drawn as polylines (arc segments included), lines, arcs, circles, ellipses or
    splines, or in blocks referenced there; curves are cut into chords at most
    ``DXF_CHORD`` off. Anything else on those layers is skipped with a note.

    Coordinates are scaled to metres by the drawing's ``$INSUNITS`` (inches, feet, mm, cm,
    dm, m); a drawing without units is read as metres, with a note that says so. The
    slab's elevation, where it has one, is its height (else ``height``); a path drawn as
    a polyline with a width has that width (else ``path_width``).
    """
    import ezdxf

    p = Path(path)
    try:
        doc = ezdxf.readfile(p)
    except OSError:
        raise HabitatError(f"{p}: no such file or not readable") from None
    except ezdxf.DXFStructureError as exc:
        raise HabitatError(f"{p}: not a valid DXF file: {exc}") from None
    notes = []
    code = int(doc.header.get("$INSUNITS", 0))
    if code == 0:
        scale = 1.0
        notes.append(f"{p}: the drawing states no units ($INSUNITS 0); read as metres")
    elif code in DXF_UNITS:
        scale = DXF_UNITS[code][1]
    else:
        raise HabitatError(f"{p}: drawing units $INSUNITS={code} are not supported "
                           f"(use {', '.join(n for n, _ in DXF_UNITS.values())})")
    layers: dict[str, list[tuple[list[list[float]], float, float]]] = {
        "SLAB": [], "OPENING": [], "JOINT": [], "PATH": []}
    skipped: dict[tuple[str, str], int] = {}
    for entity in _dxf_entities(doc.modelspace()):
        layer = entity.dxf.layer.upper()
        if layer not in layers:
            continue
        kind = entity.dxftype()
        if kind not in DXF_CURVES or (kind == "POLYLINE" and (
                entity.is_poly_face_mesh or entity.is_polygon_mesh)):
            skipped[layer, kind] = skipped.get((layer, kind), 0) + 1
            continue
        pts, elevation = _dxf_points(entity, DXF_CHORD / scale)
        width = float(entity.dxf.get("const_width", 0.0)) if kind == "LWPOLYLINE" else 0.0
        layers[layer].append(([[x * scale, y * scale] for x, y in pts], width * scale,
                              elevation * scale))
    for (layer, kind), count in sorted(skipped.items()):
        notes.append(f"{p}: layer {layer}: {count} {kind} skipped (a habitat is read from "
                     f"polylines, lines, arcs, circles, ellipses and splines)")
    if len(layers["SLAB"]) != 1:
        raise HabitatError(f"{p}: layer SLAB: expected one closed polyline, found "
                           f"{len(layers['SLAB'])}")
    outline, _, elevation = layers["SLAB"][0]
    data = {"slab": {"outline": outline, "height": elevation if elevation > 0 else height},
            "openings": [pts for pts, _, _ in layers["OPENING"]],
            "joints": [pts for pts, _, _ in layers["JOINT"]],
            "paths": [{"centreline": pts, "width": width if width > 0 else path_width}
                      for pts, width, _ in layers["PATH"]]}
    habitat = from_dict(data, str(p))
    habitat.notes.extend(notes)
    return habitat


def read(path: str | os.PathLike[str], path_width: float = 3.0) -> Habitat:
    """A habitat file, JSON or DXF by extension."""
    if str(path).lower().endswith(".dxf"):
        return read_dxf(path, path_width)
    return read_json(path)


def stadsbalkon() -> Habitat:
    """The built-in plan, modelled on the Groningen Stadsbalkon: a concave slab of about
    104 m by 42 m over the station forecourt, two expansion joints, three openings and
    three paths (walking and cycling) crossing underneath."""
    data = {
        "slab": {"outline": [[0, 0], [104, 0], [104, 30], [96, 42], [30, 42], [30, 36],
                             [0, 36]], "height": 5.0},
        "openings": [[[18, 12], [26, 12], [26, 18], [18, 18]],
                     [[58, 22], [64, 20], [66, 27], [60, 29]],
                     [[84, 8], [90, 8], [90, 13], [84, 13]]],
        "joints": [[[40, 0], [40, 42]], [[75, 0], [75, 42]]],
        "paths": [{"centreline": [[-5, 6], [50, 19], [110, 24]], "width": 3.0},
                  {"centreline": [[10, -5], [35, 47]], "width": 4.0},
                  {"centreline": [[70, -5], [80, 20], [76, 47]], "width": 3.0}],
    }
    return from_dict(data, "stadsbalkon")
