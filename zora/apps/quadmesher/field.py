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
"""

from __future__ import annotations

import numpy as np

from zora.physics.world import State

#: how far from an opening's side (in edge lengths) the field turns to run along it
SIDE_REACH = 2.0


def tangent_frames(centre: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, ...]:
    """Outward unit normals, unit east and north vectors at ``points`` (N, 3) in metres on
    a sphere about ``centre``, and sin^2 of their polar angle (0 at the poles, where east
    is arbitrary)."""
    n = points - centre
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    east = np.stack([-n[:, 1], n[:, 0], np.zeros(len(n))], axis=1)
    s2 = (east * east).sum(axis=1)
    east = east / np.sqrt(np.maximum(s2, 1e-12))[:, None]
    return n, east, np.cross(n, east), s2


def cross_field(centre: np.ndarray, normals: np.ndarray, arc_tests: np.ndarray,
                reach: float, points: np.ndarray) -> tuple[np.ndarray, ...]:
    """The field at ``points`` (N, 3): east and north vectors, the cross as
    ``exp(4i angle)`` (unit complex) and its strength in 0..1.

    The openings' sides are given by their planes' unit normals (S, 3) (planes through
    the centre) and, for each, two vectors (S, 3, 2) whose dot products with a point's
    offset from the centre are both positive along the side's arc. Within ``reach``
    metres of a side the field turns to run along it.
    """
    n, east, north, s2 = tangent_frames(centre, points)
    u = s2.astype(np.complex128)  # the horizontal, fading out at the poles
    weight = s2.copy()
    if len(normals):
        r = points - centre
        d = r @ normals.T  # (N, S)
        side = r @ arc_tests.transpose(1, 0, 2).reshape(3, -1)  # (N, 2S)
        pi, si = np.nonzero((np.abs(d) < reach) & (side[:, 0::2] > 0) & (side[:, 1::2] > 0))
        if len(pi):
            w = (1 - (d[pi, si] / reach) ** 2) ** 2
            t = np.cross(normals[si], n[pi])  # the side's direction at the point
            angle = np.arctan2((t * north[pi]).sum(axis=1), (t * east[pi]).sum(axis=1))
            np.add.at(u, pi, 4.0 * w * np.exp(4j * angle))
            np.maximum.at(weight, pi, w)
    return east, north, np.exp(1j * np.angle(u)), weight


def add_alignment_forces(stiffness: float, edge_length: float, centre: np.ndarray,
                         sides: tuple[np.ndarray, np.ndarray], state: State, p: np.ndarray,
                         rows: np.ndarray) -> None:
    """Forces turning every side of the quads ``p`` (F, 4, 3) (body rows ``rows``) towards
    the field: energy -k h^2 w cos(4 (phi - theta)) / 16 per side, with k the stiffness
    (N/m), h the edge length (m), phi the side's angle and theta, w the field's angle and
    strength at its midpoint (``sides`` as for ``cross_field``). Each side is in two
    quads, so each adds half."""
    a = p.reshape(-1, 3)
    b = np.roll(p, -1, axis=1).reshape(-1, 3)
    east, north, u, w = cross_field(centre, *sides, SIDE_REACH * edge_length, (a + b) / 2)
    d = b - a
    dx, dy = (d * east).sum(axis=1), (d * north).sum(axis=1)
    r2 = np.maximum(dx * dx + dy * dy, 1e-12)
    # sin(4 (phi - theta)) from exp(4i phi) and exp(4i theta)
    z4 = ((dx + 1j * dy) ** 4) / (r2 * r2)
    sin4 = (z4 * np.conj(u)).imag
    torque = 0.5 * stiffness * edge_length ** 2 / 4 * w * sin4  # dE/dphi, half per quad
    g = (torque / r2)[:, None] * (dx[:, None] * north - dy[:, None] * east)
    ra, rb = rows.reshape(-1), np.roll(rows, -1, axis=1).reshape(-1)
    np.add.at(state.force, rb, -g)
    np.add.at(state.force, ra, g)
