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


@njit(cache=True, inline="always")
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, inline="always")
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def _field_at(r: np.ndarray, normals: np.ndarray, arc_tests: np.ndarray,
              reach: float) -> tuple:
    """East, north (unit tangent vectors), the cross exp(4i angle) and its strength at
    offset ``r`` from the centre."""
    n = r / math.sqrt(_dot(r, r))
    east = np.array([-n[1], n[0], 0.0])
    s2 = east[0] * east[0] + east[1] * east[1]  # sin^2 of the polar angle
    east /= math.sqrt(max(s2, 1e-12))
    north = _cross(n, east)
    u = complex(s2, 0.0)  # the horizontal, fading out at the poles
    strength = s2
    for s in range(normals.shape[0]):
        d = _dot(r, normals[s])
        if abs(d) >= reach or _dot(r, arc_tests[s, :, 0]) <= 0 or \
                _dot(r, arc_tests[s, :, 1]) <= 0:
            continue
        w = (1 - (d / reach) ** 2) ** 2
        t = _cross(normals[s], n)  # the side's direction at the point
        angle = math.atan2(_dot(t, north), _dot(t, east))
        u += 4.0 * w * complex(math.cos(4 * angle), math.sin(4 * angle))
        strength = max(strength, w)
    size = abs(u)
    return east, north, (u / size if size > 1e-12 else complex(1.0, 0.0)), strength


@njit(cache=True)
def _field_points(points: np.ndarray, centre: np.ndarray, normals: np.ndarray,
                  arc_tests: np.ndarray, reach: float) -> tuple:
    m = len(points)
    east, north = np.empty((m, 3)), np.empty((m, 3))
    u, strength = np.empty(m, dtype=np.complex128), np.empty(m)
    for i in range(m):
        east[i], north[i], u[i], strength[i] = _field_at(points[i] - centre, normals,
                                                         arc_tests, reach)
    return east, north, u, strength


@njit(cache=True)
def _alignment_forces(pos: np.ndarray, rows: np.ndarray, centre: np.ndarray,
                      normals: np.ndarray, arc_tests: np.ndarray, reach: float, scale: float,
                      force: np.ndarray) -> None:
    for f in range(rows.shape[0]):
        for k in range(4):
            ia, ib = rows[f, k], rows[f, (k + 1) % 4]
            east, north, u, w = _field_at((pos[ia] + pos[ib]) / 2 - centre, normals,
                                          arc_tests, reach)
            d = pos[ib] - pos[ia]
            dx, dy = _dot(d, east), _dot(d, north)
            r2 = max(dx * dx + dy * dy, 1e-12)
            z4 = complex(dx, dy) ** 4 / (r2 * r2)
            sin4 = (z4 * u.conjugate()).imag  # sin(4 (phi - theta))
            g = (scale * w * sin4 / r2) * (dx * north - dy * east)
            force[ib] -= g
            force[ia] += g


def cross_field(centre: np.ndarray, normals: np.ndarray, arc_tests: np.ndarray,
                reach: float, points: np.ndarray) -> tuple[np.ndarray, ...]:
    """The field at ``points`` (N, 3) in metres on the sphere about ``centre``: east and
    north unit vectors (N, 3), the cross as ``exp(4i angle)`` (N,) and its strength in
    0..1 (N,). Within ``reach`` metres of an opening's side it turns to run along it."""
    return _field_points(np.ascontiguousarray(points, dtype=np.float64),
                         np.asarray(centre, dtype=np.float64), normals, arc_tests, reach)


def add_alignment_forces(stiffness: float, edge_length: float, centre: np.ndarray,
                         sides: tuple[np.ndarray, np.ndarray], state: State,
                         rows: np.ndarray) -> None:
    """Forces turning every side of the quads with body rows ``rows`` (F, 4) towards the
    field: energy -k h^2 w cos(4 (phi - theta)) / 16 per side, with k the stiffness
    (N/m), h the edge length (m), phi the side's angle and theta, w the field's angle and
    strength at its midpoint (``sides`` = (normals, arc_tests)). Each side is in two
    quads, so each adds half."""
    scale = 0.5 * stiffness * edge_length ** 2 / 4  # dE/dphi per unit w sin, half per quad
    _alignment_forces(state.pos, rows.astype(np.int64), np.asarray(centre, dtype=np.float64),
                      sides[0], sides[1], SIDE_REACH * edge_length, scale, state.force)
