"""Repellers: relations that push bodies away from lines, points and each other.

They work in plan (the xy plane): distances are horizontal and so are the forces, which
suits habitats of slabs, paths and walls. Each push has magnitude
``stiffness * (reach - distance)`` while the body is closer than its reach, where the
reach may grow with the body's ``radius`` (``reach + radius_factor * radius``). Every
push is also added to the body's ``pressure``, so agents can sense how crowded they are.

A push is soft: a crowd can press a body into the reach. A ``LineRepeller`` given a
``clearance`` also holds a hard limit: after each step, a body closer to a line than its
clearance (plus ``clearance_factor`` times its radius), or on a polygon's wrong side, is
moved out onto that distance (the world then takes away its velocity into the move).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from zora.core.component import Component, _readonly
from zora.core.properties import Property
from zora.physics.relations import GlobalRelation
from zora.physics.stability import Stiffness
from zora.physics.world import FIXED, HELD, State, World

# a body put back onto a hard limit lands this far (m) on the allowed side of it, so that
# rounding never leaves it a hair inside
_CLEAR = 1e-6
_ROUNDS = 8  # rounds of moves off the lines, for bodies where lines meet


def _polylines(points: Any, starts: Any) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    st = np.asarray(starts, dtype=np.int64).reshape(-1)
    if not np.isfinite(pts).all():
        raise ValueError("repeller points must be finite")
    if st.size and (st[0] != 0 or np.any(np.diff(st) < 2) or st[-1] > len(pts) - 2):
        raise ValueError("each polyline needs at least two points; starts must begin at 0")
    return pts, st


def segments(points: np.ndarray, starts: np.ndarray,
             closed: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Segment start points (S, 2), end points (S, 2), the polyline of each segment, and
    for each segment the index of the segment before it on its polyline (-1 if none)."""
    ends = np.append(starts[1:], len(points))
    a, b, owner, before = [], [], [], []
    first = 0
    for k, (s, e) in enumerate(zip(starts, ends, strict=True)):
        line = points[s:e]
        if closed:
            line = np.vstack([line, line[:1]])
        m = len(line) - 1
        a.append(line[:-1])
        b.append(line[1:])
        owner.append(np.full(m, k))
        prev = np.arange(first - 1, first + m - 1)
        prev[0] = first + m - 1 if closed else -1
        before.append(prev)
        first += m
    if not a:
        empty = np.zeros(0, dtype=np.int64)
        return np.zeros((0, 2)), np.zeros((0, 2)), empty, empty
    return np.concatenate(a), np.concatenate(b), np.concatenate(owner), np.concatenate(before)


def pushes_from_lines(p: np.ndarray, a: np.ndarray, b: np.ndarray, before: np.ndarray,
                      reach: np.ndarray) -> np.ndarray:
    """Sum of ``(reach - distance) * direction`` pushes (B, 2) from polyline segments.

    Each segment pushes a point whose foot of perpendicular falls inside it; each vertex
    pushes the points beyond both segments that meet there. So a body in a corner feels
    both walls at once, and a vertex in a straight run is not counted twice.

    Near an obtuse corner (the segments turning by less than 90 degrees towards the
    point) some points lie beyond one segment's end but in front of the other; there the
    first segment's push would stop at once, a step in the field that can keep a body
    moving for ever. So within the corner's wedge, where both segments push, each one's
    push fades smoothly to zero towards the line past which it stops (``_corner_fade``).
    """
    return _pushes(p, line_geometry(a, b, before), reach)


LineGeometry = tuple[np.ndarray, ...]  # a, b, before, after, free_end, band


def line_geometry(a: np.ndarray, b: np.ndarray, before: np.ndarray) -> LineGeometry:
    """What ``pushes_from_lines`` needs of polyline segments a-b (S, 2), each
    one's ``before`` (-1 at an open start): the segment after each (-1 at an open end),
    which end is free, and each end corner's fade band (``_fade_bands``). Fixed while the
    polyline is, so a repeller works it out once."""
    before = np.asarray(before, dtype=np.int64)
    free_end = np.ones(len(a), dtype=np.bool_)  # the end of an open polyline
    free_end[before[before >= 0]] = False
    after = np.full(len(a), -1, dtype=np.int64)
    after[before[before >= 0]] = np.flatnonzero(before >= 0)
    a, b = np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    return a, b, before, after, free_end, _fade_bands(a, b, after)


def _pushes(p: np.ndarray, geometry: LineGeometry, reach: np.ndarray) -> np.ndarray:
    """``pushes_from_lines`` over a polyline's ``line_geometry``."""
    out = np.zeros((len(p), 2))
    _line_pushes(np.ascontiguousarray(p, dtype=np.float64), *geometry,
                 np.ascontiguousarray(reach, dtype=np.float64), out)
    return out


def _fade_bands(a: np.ndarray, b: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Per segment, the fade band (rad) of the corner at its end: for a turn by theta
    below 90 degrees, min(theta / 2, 90 degrees - theta), else 0 (no fade: the wedge
    where both segments push reaches the segments themselves)."""
    band = np.zeros(len(a))
    has = np.flatnonzero(after >= 0)
    if has.size:
        d1 = b[has] - a[has]
        d2 = b[after[has]] - a[after[has]]
        cos = (d1 * d2).sum(axis=1) / np.maximum(
            np.hypot(*d1.T) * np.hypot(*d2.T), 1e-300)
        theta = np.arccos(np.clip(cos, -1.0, 1.0))
        band[has] = np.where(theta < 0.5 * math.pi,
                             np.minimum(0.5 * theta, 0.5 * math.pi - theta), 0.0)
    return band


@njit(cache=True)
def _push(out: np.ndarray, i: int, ax: float, ay: float, reach: float,
          weight: float = 1.0) -> None:
    d = math.sqrt(ax * ax + ay * ay)
    mag = max(reach - d, 0.0) * weight
    if d > 1e-12 and mag > 0.0:
        out[i, 0] += mag * ax / d
        out[i, 1] += mag * ay / d


@njit(cache=True)
def _corner_fade(px: float, py: float, vx: float, vy: float, along: float,
                 band: float) -> float:  # pragma: no cover
    """The weight of a segment's push near its corner vertex v: 0 on the line through v
    across the segment (the point ``along`` metres from v along the segment), rising
    smoothly to 1 at ``band`` radians from that line."""
    if band <= 0.0:
        return 1.0
    dist = math.hypot(px - vx, py - vy)
    if dist <= 1e-12:
        return 1.0
    x = math.asin(min(max(along / dist, 0.0), 1.0)) / band
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True)
def _line_push(px: float, py: float, reach: float, a: np.ndarray, b: np.ndarray,
               before: np.ndarray, after: np.ndarray, free_end: np.ndarray,
               band: np.ndarray, length: np.ndarray, t: np.ndarray, lo: int, hi: int,
               out: np.ndarray, i: int) -> None:  # pragma: no cover
    """Add to out[i] the pushes on point (px, py) of segments lo:hi (one polyline; their
    ``before`` and ``after`` index the same arrays). ``t`` is scratch space."""
    for s in range(lo, hi):
        abx, aby = b[s, 0] - a[s, 0], b[s, 1] - a[s, 1]
        denom = max(abx * abx + aby * aby, 1e-300)
        t[s] = ((px - a[s, 0]) * abx + (py - a[s, 1]) * aby) / denom  # unclamped
    for s in range(lo, hi):
        ts = t[s]
        if 0.0 < ts < 1.0:  # the foot of the perpendicular lies on the segment
            weight = 1.0
            if after[s] >= 0 and t[after[s]] > 0.0:  # in the wedge of its end corner
                weight *= _corner_fade(px, py, b[s, 0], b[s, 1], (1.0 - ts) * length[s],
                                       band[s])
            if before[s] >= 0 and t[before[s]] < 1.0:  # and of its start corner
                weight *= _corner_fade(px, py, a[s, 0], a[s, 1], ts * length[s],
                                       band[before[s]])
            abx, aby = b[s, 0] - a[s, 0], b[s, 1] - a[s, 1]
            _push(out, i, px - (a[s, 0] + ts * abx), py - (a[s, 1] + ts * aby), reach,
                  weight)
        elif ts <= 0.0:  # the vertex at its start, shared with the segment before
            t_before = t[before[s]] if before[s] >= 0 else np.inf
            if t_before >= 1.0:
                _push(out, i, px - a[s, 0], py - a[s, 1], reach)
        if ts >= 1.0 and free_end[s]:
            _push(out, i, px - b[s, 0], py - b[s, 1], reach)


@njit(cache=True)
def _lengths(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover
    length = np.empty(a.shape[0])
    for s in range(a.shape[0]):
        length[s] = math.hypot(b[s, 0] - a[s, 0], b[s, 1] - a[s, 1])
    return length


@njit(cache=True)
def _line_pushes(p: np.ndarray, a: np.ndarray, b: np.ndarray, before: np.ndarray,
                 after: np.ndarray, free_end: np.ndarray, band: np.ndarray,
                 reach: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``pushes_from_lines`` for points p (B, 2) and segments a-b (S, 2), into ``out``."""
    t = np.empty(a.shape[0])
    length = _lengths(a, b)
    for i in range(p.shape[0]):
        _line_push(p[i, 0], p[i, 1], reach[i], a, b, before, after, free_end, band,
                   length, t, 0, a.shape[0], out, i)


@njit(cache=True)
def _line_forces(rows: np.ndarray, pos: np.ndarray, radius: np.ndarray, a: np.ndarray,
                 b: np.ndarray, first: np.ndarray, before: np.ndarray, after: np.ndarray,
                 free_end: np.ndarray, band: np.ndarray, length: np.ndarray,
                 line_reach: np.ndarray, reach0: float, radius_factor: float, side: int,
                 stiffness: float, force: np.ndarray,
                 pressure: np.ndarray) -> None:  # pragma: no cover
    """``LineRepeller.add_forces`` for body ``rows``: per polyline k (segments
    ``first[k]:first[k + 1]``, ``before`` and ``after`` indexing all of them), the pushes
    within reach, or for a polygon's wrong side (side 1: bodies belong inside, 2:
    outside) a pull back across its nearest edge; summed per body over the polylines in
    order, times ``stiffness``, into ``force`` and (its length) ``pressure``."""
    t = np.empty(a.shape[0])
    acc = np.zeros((1, 2))
    for i in range(rows.shape[0]):
        r = rows[i]
        px, py = pos[r, 0], pos[r, 1]
        fx, fy = 0.0, 0.0
        for k in range(first.shape[0] - 1):
            reach = reach0 + line_reach[k] + radius_factor * radius[r]
            wrong = False
            if side != 0:
                crossings = 0
                for s in range(first[k], first[k + 1]):
                    ax, ay, bx, by = a[s, 0], a[s, 1], b[s, 0], b[s, 1]
                    if (ay > py) != (by > py) and px < ax + (py - ay) * (bx - ax) / (by - ay):
                        crossings += 1
                inside = crossings % 2 == 1
                wrong = not inside if side == 1 else inside
            if not wrong:
                acc[0, 0], acc[0, 1] = 0.0, 0.0
                _line_push(px, py, reach, a, b, before, after, free_end, band, length, t,
                           first[k], first[k + 1], acc, 0)
                fx += acc[0, 0]
                fy += acc[0, 1]
                continue
            # on the wrong side: pulled back across the nearest edge
            best, qx, qy = np.inf, 0.0, 0.0
            for s in range(first[k], first[k + 1]):
                ax, ay = a[s, 0], a[s, 1]
                abx, aby = b[s, 0] - ax, b[s, 1] - ay
                ts = ((px - ax) * abx + (py - ay) * aby) / max(abx * abx + aby * aby, 1e-300)
                ts = min(max(ts, 0.0), 1.0)
                nx, ny = ax + ts * abx, ay + ts * aby
                d = math.sqrt((px - nx) * (px - nx) + (py - ny) * (py - ny))
                if d < best:
                    best, qx, qy = d, nx, ny
            if best > 1e-12:
                fx += (reach + best) * ((qx - px) / best)
                fy += (reach + best) * ((qy - py) / best)
        fx *= stiffness
        fy *= stiffness
        force[r, 0] += fx
        force[r, 1] += fy
        pressure[r] += math.sqrt(fx * fx + fy * fy)


def nearest_on_segments(p: np.ndarray, a: np.ndarray,
                        b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For points (B, 2) and segments (S, 2): distances (B, S) and nearest points (B, S, 2)."""
    ab = b - a
    denom = np.maximum((ab * ab).sum(axis=1), 1e-300)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(axis=2) / denom, 0.0, 1.0)
    near = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - near, axis=2), near


@njit(cache=True)
def _hold_out(rows: np.ndarray, pos: np.ndarray, flags: np.ndarray,
              radius: np.ndarray, a: np.ndarray, b: np.ndarray, first: np.ndarray, side: int,
              clearance: np.ndarray, factor: float) -> bool:  # pragma: no cover
    """Move the bodies ``rows`` (not fixed or held) closer in plan than
    ``clearance[k] + factor * radius`` to polyline k (segments ``first[k]:first[k + 1]``
    of a-b), or on polygon k's wrong side (side 1: they belong inside, 2: outside), out
    onto that limit; in place. Where two lines meet, a move off one can land near the
    other: up to ``_ROUNDS`` rounds over the lines, until one moves nothing; a move that
    would put a body back over the limit it was last moved onto takes it to where the
    two limits meet (moves between two lines at a narrow angle would each take off only
    a little of what is left). Returns whether any body moved."""
    moved = False
    p = pos  # positions, read and written at a body's row
    limit = np.empty(first.shape[0] - 1)
    for n in range(rows.shape[0]):
        i = rows[n]
        if flags[i] & (FIXED | HELD):
            continue
        for k in range(first.shape[0] - 1):
            limit[k] = clearance[k] + factor * radius[i]
        # the last limit a move put the point onto: n . p >= c (none yet)
        nx_last, ny_last, c_last, k_last = 0.0, 0.0, 0.0, -1
        for _ in range(_ROUNDS):
            again = False
            for k in range(first.shape[0] - 1):
                px, py = p[i, 0], p[i, 1]
                best, qx, qy, crossings = np.inf, 0.0, 0.0, 0
                for s in range(first[k], first[k + 1]):
                    ax, ay, bx, by = a[s, 0], a[s, 1], b[s, 0], b[s, 1]
                    abx, aby = bx - ax, by - ay
                    t = ((px - ax) * abx + (py - ay) * aby) / max(abx * abx + aby * aby, 1e-300)
                    t = min(max(t, 0.0), 1.0)
                    d = math.hypot(px - (ax + t * abx), py - (ay + t * aby))
                    if d < best:
                        best, qx, qy = d, ax + t * abx, ay + t * aby
                    if (ay > py) != (by > py) and px < ax + (py - ay) * abx / aby:
                        crossings += 1
                wrong = (side == 1 and crossings % 2 == 0) or (side == 2 and crossings % 2 == 1)
                if best <= 1e-12 or not (wrong or best < limit[k]):
                    continue
                ux, uy = (px - qx) / best, (py - qy) / best  # from the line to the point
                if wrong:  # towards the side where it belongs
                    ux, uy = -ux, -uy
                c = qx * ux + qy * uy + limit[k] + _CLEAR
                x_new, y_new = qx + ux * (limit[k] + _CLEAR), qy + uy * (limit[k] + _CLEAR)
                if k_last >= 0 and k_last != k and x_new * nx_last + y_new * ny_last < c_last:
                    # the move would put it back over the last limit: where the two meet
                    det = nx_last * uy - ny_last * ux
                    if abs(det) > 1e-9:
                        x_new = (c_last * uy - ny_last * c) / det
                        y_new = (nx_last * c - c_last * ux) / det
                p[i, 0], p[i, 1] = x_new, y_new
                nx_last, ny_last, c_last, k_last = ux, uy, c, k
                moved = again = True
            if not again:
                break
    return moved


class Repeller(GlobalRelation):
    """Base of the relations that push bodies away by ``stiffness`` (N/m) per metre."""

    pushes = True

    def stiffness_pairs(self, world: World) -> list[Stiffness]:
        """The push per metre on every body it acts on, towards a fixed line or point, or
        from another of its bodies (counted as if that one were fixed, so the step's
        limit is never shorter than the true one)."""
        return [Stiffness.grounded(self._rows, self._values["stiffness"], self._uid)]


class LineRepeller(Repeller, type_name="zora.LineRepeller"):
    """Pushes the bodies of ``target`` away from polylines (in plan).

    ``points`` (P, 2) holds every vertex, ``starts`` the index where each polyline begins;
    ``line_reach`` (one per polyline, optional) adds to the reach, e.g. a path's half
    width. Closed polylines (``closed=True``) are polygons: with ``side="inside"`` bodies
    belong inside them (a slab outline), with ``"outside"`` outside (an opening); a body on
    the wrong side is pulled back across. ``side="both"`` pushes from either side (a joint).
    """

    stiffness = Property("float", 10.0, unit="N/m", min=0.0, doc="push per metre inside reach")
    reach = Property("float", 1.0, unit="m", min=0.0, doc="distance below which it pushes")
    radius_factor = Property("float", 0.0, min=0.0, max=100.0,
                             doc="the reach grows by this times the body's radius")
    closed = Property("bool", False, doc="polylines are closed polygons")
    side = Property("choice", "both", choices=("both", "inside", "outside"),
                    doc="for polygons: where the bodies belong")
    clearance_factor = Property("float", 0.0, min=0.0, max=100.0,
                                doc="the hard limit (with a clearance) grows by this times "
                                    "the body's radius")
    points = Property("array", shape=(None, 2), unit="m", readonly=True,
                      doc="every polyline's vertices, one after the other")
    starts = Property("array", dtype="int64", shape=(None,), min=0, readonly=True,
                      doc="where each polyline begins in points")
    line_reach = Property("array", shape=(None,), unit="m", readonly=True,
                          doc="added to the reach, per polyline")
    clearance = Property("array", shape=(None,), unit="m", min=0.0, readonly=True,
                         doc="the hard limit, per polyline (none: no hard limit)")

    def __init__(self, target: Component, points: Any = None, starts: Any = None,
                 line_reach: Any = None, closed: bool = False, side: str = "both",
                 name: str | None = None, clearance: Any = None, **props: Any) -> None:
        """``clearance`` (one per polyline, m, optional): the hard limit, see the module."""
        pts, st = _polylines(points if points is not None else np.zeros((0, 2)),
                             starts if starts is not None else np.zeros(0))
        extra = _per_line(line_reach, len(st), "line_reach")
        hard = None if clearance is None else _per_line(clearance, len(st), "clearance")
        if hard is not None and (hard < 0).any():
            raise ValueError("clearance: must be at least 0 m")
        self._points, self._starts, self._line_reach = pts, st, extra
        self._clearance = hard
        self._set_segments(closed)
        super().__init__(target, name, closed=closed, side=side, **props)

    def _prop_set(self, prop: Property, value: Any) -> None:
        closed = value if prop.name == "closed" else self._values.get("closed", False)
        side = value if prop.name == "side" else self._values.get("side", "both")
        if side != "both" and not closed:
            raise ValueError(f"{self.label}: side={side!r} needs closed=True")
        super()._prop_set(prop, value)
        if prop.name == "closed":
            self._set_segments(value)

    def _set_segments(self, closed: bool) -> None:
        """The segments of the polylines (``segments``) and where each polyline's segments begin."""
        self._segments = segments(self._points, self._starts, closed)
        self._first = np.searchsorted(self._segments[2], np.arange(len(self._starts) + 1))
        # the corner geometry of all the polylines at once: every segment's before and
        # after lie on its own polyline, so one line_geometry serves the kernels
        a, b, before, after, free_end, band = line_geometry(*self._segments[:2],
                                                            self._segments[3])
        self._kernel_lines = (a, b, self._first.astype(np.int64), before, after, free_end,
                              band, _lengths(a, b))

    def _prop_get(self, prop: Property) -> Any:
        if prop.kind == "array":  # the polylines, fixed when the repeller is made
            return _readonly(getattr(self, f"_{prop.name}"))
        return super()._prop_get(prop)

    def polylines(self) -> list[np.ndarray]:
        """Each polyline's vertices (K, 2), in metres."""
        ends = np.append(self._starts[1:], len(self._points))
        return [self._points[s:e] for s, e in zip(self._starts, ends, strict=True)]

    def add_forces(self, world: World, state: State) -> None:
        rows = self._rows
        if rows.size == 0 or self._segments[0].size == 0:
            return
        v = self._values
        a, b, first, before, after, free_end, band, length = self._kernel_lines
        bodies = world.bodies
        _line_forces(rows, state.pos, bodies.col("radius"), a, b, first, before, after,
                     free_end, band, length, self._line_reach, v["reach"],
                     v["radius_factor"], self._side_code(), v["stiffness"], state.force,
                     bodies.col("pressure"))

    def _side_code(self) -> int:
        """Where the bodies belong, for the kernels: 0 either side (or not a polygon),
        1 inside, 2 outside."""
        if not self._values["closed"]:
            return 0
        return {"both": 0, "inside": 1, "outside": 2}[self._values["side"]]

    def project(self, world: World) -> bool:
        """Hold the hard limit (``clearance``): move the bodies inside it, or on a
        polygon's wrong side, out onto it (positions only, see ``Constraining``); fixed
        and held bodies stay. Returns whether any body moved."""
        rows = self._rows
        a, b, _, _ = self._segments
        if self._clearance is None or rows.size == 0 or a.size == 0:
            return False
        bodies = world.bodies
        return _hold_out(rows, bodies.col("pos"), bodies.col("flags"),
                         bodies.col("radius"), a, b, self._first, self._side_code(),
                         self._clearance, self._values["clearance_factor"])


def _per_line(values: Any, count: int, name: str) -> np.ndarray:
    """One finite value per polyline (zeros if ``values`` is None)."""
    out = np.zeros(count) if values is None else np.asarray(values, dtype=np.float64).reshape(-1)
    if out.shape != (count,) or not np.isfinite(out).all():
        raise ValueError(f"{name}: expected {count} finite values")
    return out


class PointRepeller(Repeller, type_name="zora.PointRepeller"):
    """Pushes the bodies of ``target`` away from fixed points (in plan)."""

    stiffness = Property("float", 10.0, unit="N/m", min=0.0, doc="push per metre inside reach")
    reach = Property("float", 1.0, unit="m", min=0.0, doc="distance below which it pushes")
    radius_factor = Property("float", 0.0, min=0.0, max=100.0,
                             doc="the reach grows by this times the body's radius")
    points = Property("array", shape=(None, 2), unit="m", readonly=True,
                      doc="the points it pushes from")

    def __init__(self, target: Component, points: Any = None, name: str | None = None,
                 **props: Any) -> None:
        pts = np.asarray(points if points is not None else np.zeros((0, 2)),
                         dtype=np.float64).reshape(-1, 2)
        if not np.isfinite(pts).all():
            raise ValueError("repeller points must be finite")
        self._points = pts
        super().__init__(target, name, **props)

    def _prop_get(self, prop: Property) -> Any:
        if prop.kind == "array":  # the points, fixed when the repeller is made
            return _readonly(getattr(self, f"_{prop.name}"))
        return super()._prop_get(prop)

    def add_forces(self, world: World, state: State) -> None:
        rows = self._rows
        if rows.size == 0 or len(self._points) == 0:
            return
        v = self._values
        away = state.pos[rows, None, :2] - self._points[None]
        d = np.linalg.norm(away, axis=2)
        reach = v["reach"] + v["radius_factor"] * world.bodies.col("radius")[rows]
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = np.where(d[..., None] > 1e-12, away / d[..., None], 0.0)
        mag = v["stiffness"] * np.maximum(reach[:, None] - d, 0.0)
        f = (mag[..., None] * unit).sum(axis=1)
        state.force[rows, :2] += f
        world.bodies.col("pressure")[rows] += np.linalg.norm(f, axis=1)


class PairRepeller(Repeller, type_name="zora.PairRepeller"):
    """Bodies of a group push each other apart (in plan) when closer than their reach.

    Two bodies i, j push while ``distance < scale * (radius_i + radius_j) + reach``, each
    with ``stiffness * (that - distance)``. Neighbours are found with a k-d tree, never by
    testing all pairs.
    """

    stiffness = Property("float", 10.0, unit="N/m", min=0.0, doc="push per metre of overlap")
    scale = Property("float", 1.0, min=0.0, max=100.0,
                     doc="the reach of a pair is scale times the sum of the radii (+ reach)")
    reach = Property("float", 0.0, unit="m", min=0.0, doc="added to every pair's reach")

    def add_forces(self, world: World, state: State) -> None:
        rows = self._rows
        if rows.size < 2:
            return
        v = self._values
        p = state.pos[rows, :2]
        radius = world.bodies.col("radius")[rows]
        cutoff = 2 * v["scale"] * float(radius.max()) + v["reach"]
        if cutoff <= 0:
            return
        pairs = cKDTree(p).query_pairs(cutoff, output_type="ndarray")
        if len(pairs) == 0:
            return
        _pair_forces(pairs, rows, state.pos, radius, v["scale"], v["reach"], v["stiffness"],
                     state.force, world.bodies.col("pressure"))


@njit(cache=True)
def _pair_forces(pairs: np.ndarray, rows: np.ndarray, pos: np.ndarray, radius: np.ndarray,
                 scale: float, reach: float, stiffness: float, force: np.ndarray,
                 pressure: np.ndarray) -> None:  # pragma: no cover
    """``PairRepeller.add_forces`` for ``pairs`` (P, 2) of indices into ``rows`` (the
    group's body rows; ``radius`` per group body): each pair's push, summed per body
    over the a ends in pair order, then over the b ends, into ``force`` and ``pressure``."""
    n = rows.shape[0]
    total = np.zeros((n, 2))
    load = np.zeros(n)
    fx = np.empty(pairs.shape[0])
    fy = np.empty(pairs.shape[0])
    push = np.empty(pairs.shape[0])
    for e in range(pairs.shape[0]):
        i, j = pairs[e, 0], pairs[e, 1]
        ax = pos[rows[i], 0] - pos[rows[j], 0]
        ay = pos[rows[i], 1] - pos[rows[j], 1]
        d = math.sqrt(ax * ax + ay * ay)
        target = scale * (radius[i] + radius[j]) + reach
        push[e] = stiffness * max(target - d, 0.0)
        ux, uy = (ax / d, ay / d) if d > 1e-12 else (0.0, 0.0)
        fx[e] = push[e] * ux
        fy[e] = push[e] * uy
    for e in range(pairs.shape[0]):
        i = pairs[e, 0]
        total[i, 0] += fx[e]
        total[i, 1] += fy[e]
    for e in range(pairs.shape[0]):
        j = pairs[e, 1]
        total[j, 0] += -fx[e]
        total[j, 1] += -fy[e]
    for e in range(pairs.shape[0]):
        load[pairs[e, 0]] += push[e]
    for e in range(pairs.shape[0]):
        load[pairs[e, 1]] += push[e]
    for k in range(n):
        force[rows[k], 0] += total[k, 0]
        force[rows[k], 1] += total[k, 1]
        pressure[rows[k]] += load[k]
