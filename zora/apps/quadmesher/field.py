"""The direction field the mesh's edges turn towards: along and across the lines they follow.

A quad mesh can only follow the floor line and the openings' sides with straight chains of
edges if its rows already run that way; pulled onto a line they cross at an angle, the
chains become staircases and the quads beside them fold. So every quad side is turned
towards the nearest of four directions of a cross field on the sphere (directions 90
degrees apart count as one): the horizontal and the vertical, which run along and across
the floor line everywhere (the floor is level), turned near each opening to run along its
sides. At the poles the horizontal has no direction and the field lets go.

Angles are taken in each point's tangent plane from the horizontal (east), anticlockwise
seen from outside; a cross is held as ``exp(4i angle)``, so its four directions are one.
The openings' sides are given by their planes' unit normals (S, 3) (planes through the
centre) and, for each, two vectors (S, 3, 2) whose dot products with a point's offset from
the centre are both positive along the side's arc.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from zora.physics.world import State

#: how far from an opening's side (in edge lengths) the field turns to run along it
SIDE_REACH = 2.0


@njit(cache=True)
def _field_at(rx: float, ry: float, rz: float, normals: np.ndarray, arc_tests: np.ndarray,
              reach: float, coherent: bool) -> tuple:
    """East and north (unit tangent vectors, as x, y, z each), the cross exp(4i angle)
    and its strength at offset (rx, ry, rz) from the centre; scalars only, so the
    per-edge loop allocates nothing."""
    s = math.sqrt(rx * rx + ry * ry + rz * rz)
    nx, ny, nz = rx / s, ry / s, rz / s
    s2 = -ny * -ny + nx * nx  # sin^2 of the polar angle
    q = math.sqrt(max(s2, 1e-12))
    ex, ey, ez = -ny / q, nx / q, 0.0 / q
    # north = n x east
    ox, oy, oz = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex
    u = complex(s2, 0.0)  # the horizontal, fading out at the poles
    strength = s2
    total = s2  # the weights summed: |u| / total is how far the crosses agree
    for k in range(normals.shape[0]):
        mx, my, mz = normals[k, 0], normals[k, 1], normals[k, 2]
        d = rx * mx + ry * my + rz * mz
        if abs(d) >= reach or \
                rx * arc_tests[k, 0, 0] + ry * arc_tests[k, 1, 0] + rz * arc_tests[k, 2, 0] <= 0 \
                or rx * arc_tests[k, 0, 1] + ry * arc_tests[k, 1, 1] \
                + rz * arc_tests[k, 2, 1] <= 0:
            continue
        w = (1 - (d / reach) ** 2) ** 2
        # the side's direction at the point: its plane's normal x n
        tx, ty, tz = my * nz - mz * ny, mz * nx - mx * nz, mx * ny - my * nx
        angle = math.atan2(tx * ox + ty * oy + tz * oz, tx * ex + ty * ey + tz * ez)
        u += 4.0 * w * complex(math.cos(4 * angle), math.sin(4 * angle))
        strength = max(strength, w)
        total += 4.0 * w
    size = abs(u)
    # where the crosses disagree the field is weak, not a strong pull to their average
    coherence = (size / total if total > 1e-12 else 0.0) if coherent else 1.0
    return ex, ey, ez, ox, oy, oz, (u / size if size > 1e-12 else complex(1.0, 0.0)), \
        strength * coherence


@njit(cache=True)
def _field_points(points: np.ndarray, centre: np.ndarray, normals: np.ndarray,
                  arc_tests: np.ndarray, reach: float, coherent: bool) -> tuple:
    m = len(points)
    east, north = np.empty((m, 3)), np.empty((m, 3))
    u, strength = np.empty(m, dtype=np.complex128), np.empty(m)
    for i in range(m):
        ex, ey, ez, ox, oy, oz, u[i], strength[i] = _field_at(
            points[i, 0] - centre[0], points[i, 1] - centre[1], points[i, 2] - centre[2],
            normals, arc_tests, reach, coherent)
        east[i, 0], east[i, 1], east[i, 2] = ex, ey, ez
        north[i, 0], north[i, 1], north[i, 2] = ox, oy, oz
    return east, north, u, strength


@njit(cache=True)
def _alignment_forces(pos: np.ndarray, rows: np.ndarray, centre: np.ndarray,
                      normals: np.ndarray, arc_tests: np.ndarray, reach: float, scale: float,
                      coherent: bool, force: np.ndarray) -> None:
    for f in range(rows.shape[0]):
        for k in range(4):
            ia, ib = rows[f, k], rows[f, (k + 1) % 4]
            ex, ey, ez, ox, oy, oz, u, w = _field_at(
                (pos[ia, 0] + pos[ib, 0]) / 2 - centre[0],
                (pos[ia, 1] + pos[ib, 1]) / 2 - centre[1],
                (pos[ia, 2] + pos[ib, 2]) / 2 - centre[2], normals, arc_tests, reach,
                coherent)
            d0, d1, d2 = pos[ib, 0] - pos[ia, 0], pos[ib, 1] - pos[ia, 1], \
                pos[ib, 2] - pos[ia, 2]
            dx = d0 * ex + d1 * ey + d2 * ez
            dy = d0 * ox + d1 * oy + d2 * oz
            r2 = max(dx * dx + dy * dy, 1e-12)
            z4 = complex(dx, dy) ** 4 / (r2 * r2)
            sin4 = (z4 * u.conjugate()).imag  # sin(4 (phi - theta))
            c = scale * w * sin4 / r2
            gx, gy, gz = c * (dx * ox - dy * ex), c * (dx * oy - dy * ey), \
                c * (dx * oz - dy * ez)
            force[ib, 0] -= gx
            force[ib, 1] -= gy
            force[ib, 2] -= gz
            force[ia, 0] += gx
            force[ia, 1] += gy
            force[ia, 2] += gz


def cross_field(centre: np.ndarray, normals: np.ndarray, arc_tests: np.ndarray,
                reach: float, points: np.ndarray,
                coherent: bool = False) -> tuple[np.ndarray, ...]:
    """The field at ``points`` (N, 3) in metres on the sphere about ``centre``: east and
    north unit vectors (N, 3), the cross as ``exp(4i angle)`` (N,) and its strength in
    0..1 (N,). Within ``reach`` metres of an opening's side it turns to run along it;
    ``coherent``: the strength is also scaled by how far the crosses there agree."""
    return _field_points(np.ascontiguousarray(points, dtype=np.float64),
                         np.asarray(centre, dtype=np.float64), normals, arc_tests, reach,
                         coherent)


def add_alignment_forces(stiffness: float, edge_length: float, centre: np.ndarray,
                         sides: tuple[np.ndarray, np.ndarray], state: State,
                         rows: np.ndarray, size: float = 1.0, keep_angle: bool = False) -> None:
    """Forces turning every side of the quads with body rows ``rows`` (F, 4) towards the
    field: energy -k h^2 w cos(4 (phi - theta)) / 16 per side, with k the stiffness
    (N/m), h the edge length (m), phi the side's angle and theta, w the field's angle and
    strength at its midpoint (``sides`` = (normals, arc_tests)). Each side is in two
    quads, so each adds half.

    Each side reaches ``SIDE_REACH`` edge lengths; ``size`` is the growing sphere's radius
    over the scene's. The bands are as wide in metres on the growing sphere as on the full
    one, and the pull grows with the sphere: on a sphere a third of the size the bands lie
    over one another, and at full pull, with several openings, their crossing directions
    sheared and folded the coarse young mesh until it shrank into a crumpled patch whose
    edges were too short to split, and collapsed (the wide early bands are what aligns
    the rows; without a field while growing the shipped scenes come out much less even).
    With ``keep_angle`` the reach shrinks with the sphere instead, so each band keeps the
    angle it has on the full sphere, at full pull, and the field is weak where the
    crosses disagree."""
    size = min(size, 1.0)
    if not keep_angle:
        stiffness = stiffness * size
    scale = 0.5 * stiffness * edge_length ** 2 / 4  # dE/dphi per unit w sin, half per quad
    reach = SIDE_REACH * edge_length * (size if keep_angle else 1.0)
    _alignment_forces(state.pos, rows.astype(np.int64), np.asarray(centre, dtype=np.float64),
                      sides[0], sides[1], reach, scale, keep_angle, state.force)
