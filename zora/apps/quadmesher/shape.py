"""The forces that shape each quad, and the magnetic planes', as compiled loops.

``quad_shape_forces``: the diagonal connection and the diagonals' coupling of every quad.
Each pass runs over the faces in order and adds one corner's share at a time (the order
the vectorised version summed in, so the results are the same bits).
``plane_forces``: nodes near a magnetic plane pulled onto it, quad centres near it pushed
off. ``diagonal_rest_lengths``: the diagonals' rest lengths from the quads' edges.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _norm(x: float, y: float, z: float) -> float:
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True)
def quad_shape_forces(pos: np.ndarray, rows: np.ndarray, connection: float,
                      diagonal: float, force: np.ndarray) -> None:
    """Add the shape forces of the quads with body rows ``rows`` (F, 4) at ``pos`` (m)
    to ``force`` (N).

    ``connection`` (N/m) pulls the midpoints of each quad's two diagonals together
    (convex, as planar as can be). ``diagonal`` (N/m, the diagonal springs' stiffness)
    adds the part of the diagonal springs' energy gradient that runs through the edges:
    their rest length R = sqrt(a^2 + b^2) follows the mean opposite edges a and b.
    """
    nf = rows.shape[0]
    half = np.empty((nf, 3))  # connection / 2 per face
    for f in range(nf):
        r0, r1, r2, r3 = rows[f, 0], rows[f, 1], rows[f, 2], rows[f, 3]
        for c in range(3):
            half[f, c] = (connection * ((pos[r1, c] + pos[r3, c]) - (pos[r0, c] + pos[r2, c]))
                          / 2) / 2
    for corner, sign in ((0, 1.0), (2, 1.0), (1, -1.0), (3, -1.0)):
        for f in range(nf):
            r = rows[f, corner]
            for c in range(3):
                force[r, c] += sign * half[f, c]
    # the diagonals: unit edges 01 12 23 30, mean opposite lengths, the tension
    unit = np.empty((nf, 4, 3))
    scale = np.empty((nf, 4))
    lengths = np.empty((nf, 4))
    for f in range(nf):
        length = lengths[f]
        for e in range(4):
            ra, rb = rows[f, e], rows[f, (e + 1) % 4]
            dx = pos[rb, 0] - pos[ra, 0]
            dy = pos[rb, 1] - pos[ra, 1]
            dz = pos[rb, 2] - pos[ra, 2]
            length[e] = _norm(dx, dy, dz)
            m = max(length[e], 1e-12)
            unit[f, e, 0] = dx / m
            unit[f, e, 1] = dy / m
            unit[f, e, 2] = dz / m
        a = (length[0] + length[2]) / 2
        b = (length[1] + length[3]) / 2
        rest = math.sqrt(a * a + b * b)
        r0, r1, r2, r3 = rows[f, 0], rows[f, 1], rows[f, 2], rows[f, 3]
        d1 = _norm(pos[r2, 0] - pos[r0, 0], pos[r2, 1] - pos[r0, 1], pos[r2, 2] - pos[r0, 2])
        d2 = _norm(pos[r3, 0] - pos[r1, 0], pos[r3, 1] - pos[r1, 1], pos[r3, 2] - pos[r1, 2])
        tension = diagonal * ((d1 - rest) + (d2 - rest)) / max(rest, 1e-12)
        scale[f, 0] = tension * a / 2
        scale[f, 1] = tension * b / 2
        scale[f, 2] = tension * a / 2
        scale[f, 3] = tension * b / 2
    for e in range(4):
        # d(length_e)/d(p_e+1) = unit_e, d/d(p_e) = -unit_e; dR/d(length_e) = share/(2R)
        for f in range(nf):
            r = rows[f, (e + 1) % 4]
            for c in range(3):
                force[r, c] += scale[f, e] * unit[f, e, c]
        for f in range(nf):
            r = rows[f, e]
            for c in range(3):
                force[r, c] += -(scale[f, e] * unit[f, e, c])


@njit(cache=True)
def plane_forces(pos: np.ndarray, rows: np.ndarray, node_rows: np.ndarray,
                 centre: np.ndarray, points: np.ndarray, normals: np.ndarray,
                 arcs: np.ndarray, has_arc: np.ndarray, stiffness: float, reach: float,
                 force: np.ndarray) -> None:
    """Add the magnetic planes' forces (N): each plane (a point and unit normal, (P, 3)
    each) pulls the nodes ``node_rows`` within ``reach`` (m) of it onto it and pushes the
    centres of the quads ``rows`` (F, 4) within reach off it (their corners share the
    push), both as k d (1 - (d / reach)^2)^2, fading smoothly to zero at the reach. A
    plane with an arc (``has_arc``) acts only between its ends, seen from ``centre``: where
    the offset from the centre has positive dot products with both ``arcs[p, :, 0]`` and
    ``arcs[p, :, 1]``."""
    for p in range(points.shape[0]):
        nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
        for i in range(node_rows.shape[0]):
            r = node_rows[i]
            d = (pos[r, 0] - points[p, 0]) * nx + (pos[r, 1] - points[p, 1]) * ny \
                + (pos[r, 2] - points[p, 2]) * nz
            if abs(d) >= reach or not _within(pos[r, 0], pos[r, 1], pos[r, 2], centre,
                                              arcs, has_arc, p):
                continue
            t = d / reach
            pull = stiffness * d * (1 - t * t) ** 2
            force[r, 0] -= pull * nx
            force[r, 1] -= pull * ny
            force[r, 2] -= pull * nz
        for f in range(rows.shape[0]):
            cx = (pos[rows[f, 0], 0] + pos[rows[f, 1], 0] + pos[rows[f, 2], 0]
                  + pos[rows[f, 3], 0]) / 4
            cy = (pos[rows[f, 0], 1] + pos[rows[f, 1], 1] + pos[rows[f, 2], 1]
                  + pos[rows[f, 3], 1]) / 4
            cz = (pos[rows[f, 0], 2] + pos[rows[f, 1], 2] + pos[rows[f, 2], 2]
                  + pos[rows[f, 3], 2]) / 4
            d = (cx - points[p, 0]) * nx + (cy - points[p, 1]) * ny + (cz - points[p, 2]) * nz
            if abs(d) >= reach or not _within(cx, cy, cz, centre, arcs, has_arc, p):
                continue
            t = d / reach
            push = stiffness * d * (1 - t * t) ** 2
            for corner in range(4):
                r = rows[f, corner]
                force[r, 0] += push * nx
                force[r, 1] += push * ny
                force[r, 2] += push * nz


@njit(cache=True)
def _within(x: float, y: float, z: float, centre: np.ndarray, arcs: np.ndarray,
            has_arc: np.ndarray, p: int) -> bool:
    if not has_arc[p]:
        return True
    ox, oy, oz = x - centre[0], y - centre[1], z - centre[2]
    return ox * arcs[p, 0, 0] + oy * arcs[p, 1, 0] + oz * arcs[p, 2, 0] > 0 and \
        ox * arcs[p, 0, 1] + oy * arcs[p, 1, 1] + oz * arcs[p, 2, 1] > 0


@njit(cache=True)
def diagonal_rest_lengths(pos: np.ndarray, rows: np.ndarray, out: np.ndarray) -> None:
    """``out`` (2F,): the rest length sqrt(a^2 + b^2) of both diagonals of each quad
    (rows (F, 4)), with a and b the means of its opposite edges (m); first diagonals 0-2,
    then 1-3."""
    nf = rows.shape[0]
    for f in range(nf):
        r0, r1, r2, r3 = rows[f, 0], rows[f, 1], rows[f, 2], rows[f, 3]
        e0 = _norm(pos[r1, 0] - pos[r0, 0], pos[r1, 1] - pos[r0, 1], pos[r1, 2] - pos[r0, 2])
        e1 = _norm(pos[r2, 0] - pos[r1, 0], pos[r2, 1] - pos[r1, 1], pos[r2, 2] - pos[r1, 2])
        e2 = _norm(pos[r3, 0] - pos[r2, 0], pos[r3, 1] - pos[r2, 1], pos[r3, 2] - pos[r2, 2])
        e3 = _norm(pos[r0, 0] - pos[r3, 0], pos[r0, 1] - pos[r3, 1], pos[r0, 2] - pos[r3, 2])
        a = (e0 + e2) / 2
        b = (e1 + e3) / 2
        out[f] = math.sqrt(a * a + b * b)
        out[nf + f] = out[f]


@njit(cache=True)
def fold_forces(pos: np.ndarray, rows: np.ndarray, centre: np.ndarray, stiffness: float,
                gap: float, force: np.ndarray) -> None:
    """Keep the corners of quads (body rows (F, 4), counter-clockwise seen from outside
    the sphere about ``centre``) from folding. A corner of a sound quad lies outside the
    diagonal that joins its two neighbours; where it comes closer to that diagonal than
    ``gap`` (m), or crosses it (a fold), the energy stiffness / 2 x (gap - depth)^2
    pushes it back out and the diagonal's ends the other way (the exact gradient of
    that energy, as a spring's, so it adds no motion of its own)."""
    nf = rows.shape[0]
    for f in range(nf):
        nx = ny = nz = 0.0
        for k in range(4):
            nx += pos[rows[f, k], 0] / 4
            ny += pos[rows[f, k], 1] / 4
            nz += pos[rows[f, k], 2] / 4
        nx, ny, nz = nx - centre[0], ny - centre[1], nz - centre[2]
        m = _norm(nx, ny, nz)
        if m < 1e-12:
            continue
        nx, ny, nz = nx / m, ny / m, nz / m
        for k in range(4):
            v, nxt, prv = rows[f, k], rows[f, (k + 1) % 4], rows[f, (k + 3) % 4]
            ex, ey, ez = pos[nxt, 0] - pos[prv, 0], pos[nxt, 1] - pos[prv, 1], \
                pos[nxt, 2] - pos[prv, 2]
            le = _norm(ex, ey, ez)
            if le < 1e-12:
                continue
            ex, ey, ez = ex / le, ey / le, ez / le
            # outwards from the diagonal, in the quad's plane: e x n
            dx, dy, dz = ey * nz - ez * ny, ez * nx - ex * nz, ex * ny - ey * nx
            rx, ry, rz = pos[v, 0] - pos[prv, 0], pos[v, 1] - pos[prv, 1], \
                pos[v, 2] - pos[prv, 2]
            depth = rx * dx + ry * dy + rz * dz
            if depth >= gap:
                continue
            t = (rx * ex + ry * ey + rz * ez) / le  # where v stands along the diagonal
            mag = stiffness * (gap - depth)
            fx, fy, fz = mag * dx, mag * dy, mag * dz
            force[v, 0] += fx
            force[v, 1] += fy
            force[v, 2] += fz
            force[prv, 0] -= (1 - t) * fx
            force[prv, 1] -= (1 - t) * fy
            force[prv, 2] -= (1 - t) * fz
            force[nxt, 0] -= t * fx
            force[nxt, 1] -= t * fy
            force[nxt, 2] -= t * fz
