"""Where the mesh's eight valence-3 nodes go: the start's turn that keeps them off the
openings.

In a closed quad mesh of a sphere (Euler characteristic 2) the nodes' valences fall
short of four by 8 in all. Grown from the cut cube by strips, the mesh keeps the cube's
eight corners as its valence-3 nodes, and they stay near the corners' directions: within
about 5 degrees of azimuth, at about 40 degrees of elevation above and below the centre
(35 at the start; measured on a generated scene at steps 500-3,000). The four below lie
under the floor of every shipped and generated scene. One of the four above that comes to
lie on an opening's side or at its corner leaves a frame with a corner far off square: a
valence-3 corner gives its two outer frames 135 degrees each, a valence-3 node on a side
one frame with a corner of nearly 180.

``corner_turn`` is the turn about the vertical (degrees, 0..90: the cube repeats every
quarter turn) that keeps the four upper corners farthest, along the sphere, from every
opening. ``lands_badly`` says whether a turn leaves one inside an opening or near its
side; ``added_turn`` is what ``quadmesher(place_corners=...)`` adds to the start's turn.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from zora.apps.quadmesher.scene import inside_opening
from zora.physics.numerics import dot, norm

#: the upper valence-3 nodes' elevation over the centre once grown (degrees): 38-41 on a
#: generated scene, 35 at the start
CORNER_ELEVATION = 40.0


def upper_corners(turn: float) -> np.ndarray:
    """Unit directions (4, 3) of the cube's upper corners, turned ``turn`` degrees about
    the vertical, at ``CORNER_ELEVATION``."""
    el = math.radians(CORNER_ELEVATION)
    az = np.radians(45.0 + 90.0 * np.arange(4) + turn)
    return np.stack([math.cos(el) * np.cos(az), math.cos(el) * np.sin(az),
                     np.full(4, math.sin(el))], axis=1)


def opening_gaps(directions: np.ndarray, corners: np.ndarray,
                 centre: np.ndarray) -> np.ndarray:
    """The angles (radians, (N,)) from the unit ``directions`` (N, 3) to an opening with
    ``corners`` (4, 3) (m) seen from ``centre``: 0 inside it, else to its nearest side
    or corner."""
    u = corners - centre
    u = u / np.linalg.norm(u, axis=1)[:, None]
    best = np.full(len(directions), math.inf)
    for m in range(4):
        a, b = u[m], u[(m + 1) % 4]
        n = np.cross(a, b)
        n /= norm(n)
        # the nearest point of the side's great circle
        foot = directions - dot(directions, n)[:, None] * n
        foot /= np.maximum(norm(foot), 1e-12)[:, None]
        along = (dot(np.cross(a, foot), n) > 0) & (dot(np.cross(foot, b), n) > 0)
        side = np.arccos(np.minimum(1.0, dot(directions, foot)))
        best = np.where(along, np.minimum(best, side), best)
        best = np.minimum(best, np.arccos(np.clip(dot(directions, a), -1.0, 1.0)))
    return np.where(inside_opening(directions, corners, centre), 0.0, best)


#: an upper corner this many edge lengths or more from every opening's side lands well:
#: over 240 runs of 33 scenes and neighbouring settings, 5 % of those left a frame with a
#: corner over 60 degrees off square, 70 % of those with a corner inside an opening or
#: within an edge length of its side
CLEAR_EDGES = 1.0
#: an upper corner whose nearest opening corner is at most this much (edge lengths)
#: farther than the opening itself lands at that corner: the corner node takes the
#: valence 3 and its two outer frames share the 270 degrees, 45 off square each. Such a
#: start is not turned: over the 240 runs, 17 of the 73 that land at a corner within an
#: edge length had a frame corner over 60 (of the others 17 of 167), but turning them
#: too gave 38 such runs of 360 (with 120 held-out) against 55, at the cost of 251 at
#: every target against 255 and the built-in's CV (0.130 against 0.116)
AT_CORNER_EDGES = 0.2
#: what ``quadmesher(place_corners=...)`` may be
PLACE_CORNERS = ("auto", "always", "off")


def landings(scene: Any, turn: float) -> list[tuple[float, str]]:
    """Where each of the four upper corners lands with the start turned ``turn``
    (degrees), by the opening nearest it: the gap along the sphere (edge lengths:
    ``scene``'s ``edge_length``) and ``"inside"``, ``"side"`` (nearest a side),
    ``"corner"`` (at an opening's corner) or ``"clear"`` (no openings; the gap inf)."""
    centre, h = scene.centre, scene.edge_length / scene.radius
    rays = upper_corners(turn)
    out = [(math.inf, "clear")] * len(rays)
    for o in scene.openings:
        gaps = opening_gaps(rays, o, centre) / h
        u = o - centre
        u = u / np.linalg.norm(u, axis=1)[:, None]
        to_corner = np.arccos(np.clip(rays @ u.T, -1.0, 1.0).max(axis=1)) / h
        for k, gap in enumerate(gaps.tolist()):
            if gap < out[k][0]:
                kind = "inside" if gap == 0.0 else \
                    "corner" if to_corner[k] <= gap + AT_CORNER_EDGES else "side"
                out[k] = (gap, kind)
    return out


def lands_badly(scene: Any, turn: float) -> bool:
    """Whether, with the start turned ``turn`` (degrees), an upper corner lies inside an
    opening or less than ``CLEAR_EDGES`` from its side (at its corner is not turned:
    see ``AT_CORNER_EDGES``)."""
    return any(kind in ("inside", "side") and gap < CLEAR_EDGES
               for gap, kind in landings(scene, turn))


def added_turn(scene: Any, start_turn: float, mode: str) -> float:
    """The turn (degrees) ``place_corners`` = ``mode`` adds to ``start_turn``: "always"
    ``corner_turn``; "auto" ``corner_turn - start_turn`` (the start then at
    ``corner_turn``) if at ``start_turn`` the corners land badly, else 0; "off" 0."""
    if mode not in PLACE_CORNERS:
        raise ValueError(f"place_corners must be one of {', '.join(PLACE_CORNERS)}, "
                         f"not {mode!r}")
    if mode == "always":
        return corner_turn(scene)
    if mode == "auto" and lands_badly(scene, start_turn):
        return corner_turn(scene) - start_turn
    return 0.0


def corner_turn(scene: Any, step: float = 1.0) -> float:
    """The start's turn (degrees, 0..90) whose upper corners lie farthest from every
    opening of ``scene`` (the least gap of the four, along the sphere); 0 without
    openings, the smallest such turn on a tie."""
    openings = scene.openings
    if not openings:
        return 0.0
    centre = scene.centre
    turns = np.arange(0.0, 90.0, step)
    rays = np.vstack([upper_corners(t) for t in turns])
    gaps = np.min([opening_gaps(rays, o, centre) for o in openings], axis=0)
    return float(turns[int(np.argmax(gaps.reshape(len(turns), 4).min(axis=1)))])
