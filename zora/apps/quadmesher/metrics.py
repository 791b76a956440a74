"""The QuadMesher's quality measures (printed by ``zora info``, checked in the tests)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from zora.apps.quadmesher.boards import folded_corners, frame_id
from zora.apps.quadmesher.frames import kept_faces
from zora.apps.quadmesher.topology import face_edges
from zora.physics.numerics import dot, norm


def measure(mesher: Any) -> dict[str, Any]:
    """Faces, irregular nodes, Euler characteristic, edge lengths, corner angles (of the
    whole mesh and of the quads that become frames), planarity, distance from the sphere
    and alignment with the magnetic planes; and how many of the scene's gaps no whole number
    of quads fits (``misfit_gaps``)."""
    mesh = mesher.mesh
    pos, faces = mesher.mesh_geometry()
    scene = mesher.scene()
    index_edges = face_edges(faces)
    lengths = np.linalg.norm(pos[index_edges[:, 1]] - pos[index_edges[:, 0]], axis=1)
    p = pos[faces]
    angle_dev = corner_deviation(p)
    d1, d2 = p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]
    w = p[:, 1] - p[:, 0]
    n = np.cross(d1, d2)
    skew = np.abs((w * n).sum(axis=1)) / np.maximum(np.linalg.norm(n, axis=1), 1e-12)
    planarity = skew / ((np.linalg.norm(d1, axis=1) + np.linalg.norm(d2, axis=1)) / 2)
    radial = np.abs(np.linalg.norm(pos - scene.centre, axis=1) - scene.radius) / scene.radius
    valence = np.bincount(faces.ravel(), minlength=len(pos))
    out = {
        "faces": len(faces),
        "nodes": len(pos),
        "all_quads": bool(faces.shape[1] == 4),
        "closed_manifold": not mesh.problems(),
        "euler_characteristic": mesh.euler(),
        "irregular_nodes": int((valence != 4).sum()),
        "edge_length_mean_m": float(lengths.mean()),
        "edge_length_cv": float(lengths.std() / lengths.mean()),
        "angle_deviation_mean_deg": float(angle_dev.mean()),
        "angle_deviation_max_deg": float(angle_dev.max()),
        "planarity_mean": float(planarity.mean()),
        "sphere_distance_max": float(radial.max()),
    }
    # the quads that become frames (above the floor, outside the openings): what is built
    built = frame_corner_deviation(mesher)
    out["frames"] = len(built)
    if not len(built):
        built = np.zeros((1, 4))
    out["frame_angle_deviation_mean_deg"] = float(built.mean())
    out["frame_angle_deviation_max_deg"] = float(built.max())
    out["frame_corners_over_45_deg"] = int((built > 45.0).sum())
    out["folded_quads"] = int(folded_corners(p, scene.centre).any(axis=1).sum())
    out.update(alignment(mesher, pos, index_edges))
    # gaps that no whole number of quads fits (Scene.misfits): where the edges come out
    # less even, whatever the mesher does; a sweep's table shows which settings have them
    out["misfit_gaps"] = len(scene.misfits(mesher.edge_length))
    return out


#: a frame corner this far off square (degrees) or more is noted: its two boards meet
#: nearly in line (under 30 or over 150 degrees), a fabrication problem the mean hides
OFF_SQUARE_NOTE = 60.0


def off_square_frames(mesher: Any, limit: float = OFF_SQUARE_NOTE) -> list[tuple[str, float]]:
    """The frames (ids as ``boards.frame_id`` names their boards) with a corner more
    than ``limit`` degrees off square, each with its worst corner's deviation
    (degrees), worst first."""
    worst = frame_corner_deviation(mesher).max(axis=1, initial=0.0)
    over = np.flatnonzero(worst > limit)
    over = over[np.argsort(-worst[over], kind="stable")]
    return [(frame_id(f, len(worst)), float(worst[f])) for f in over.tolist()]


def frame_corner_deviation(mesher: Any) -> np.ndarray:
    """Each corner's deviation from 90 degrees (F, 4) of the quads that become frames
    (``frames.kept_faces``), in frame order; (0, 4) if there are none."""
    pos, faces = kept_faces(mesher)
    return corner_deviation(pos[faces]) if len(faces) else np.zeros((0, 4))


def corner_deviation(p: np.ndarray) -> np.ndarray:
    """For quads (F, 4, 3) in metres: each corner angle's deviation from 90 degrees (F, 4)."""
    prev, nxt = np.roll(p, 1, axis=1) - p, np.roll(p, -1, axis=1) - p
    cos = (prev * nxt).sum(axis=2) / np.maximum(
        np.linalg.norm(prev, axis=2) * np.linalg.norm(nxt, axis=2), 1e-12)
    return np.abs(np.degrees(np.arccos(np.clip(cos, -1, 1))) - 90.0)


def alignment(mesher: Any, pos: np.ndarray, edges: np.ndarray,
              tolerance: float | None = None) -> dict[str, float]:
    """For the floor line and each opening's edges: the share of the curve (plane on
    sphere) that mesh edges lying on that plane follow."""
    scene = mesher.scene()
    h = mesher.edge_length  # the one edge length: the scene file only suggests it
    tol = tolerance if tolerance is not None else 0.05 * h
    out: dict[str, float] = {}
    shares = []
    for name, point, normal, arc in scene.planes():
        d = dot(pos - point, normal)
        on = (np.abs(d[edges[:, 0]]) < tol) & (np.abs(d[edges[:, 1]]) < tol)
        samples = plane_curve(scene, point, normal, arc)
        if not on.any():
            share = 0.0
        else:
            a, b = pos[edges[on, 0]], pos[edges[on, 1]]
            ab = b - a
            t = np.clip(((samples[:, None] - a[None]) * ab[None]).sum(2)
                        / np.maximum((ab * ab).sum(1), 1e-12)[None], 0, 1)
            near = a[None] + t[..., None] * ab[None]
            dist = np.linalg.norm(samples[:, None] - near, axis=2).min(axis=1)
            share = float((dist < 0.5 * h).mean())
        shares.append(share)
        if name == "floor":
            out["floor_alignment"] = share
    openings = shares[1:]
    out["opening_alignment_min"] = float(min(openings)) if openings else 1.0
    out["opening_alignment_mean"] = float(np.mean(openings)) if openings else 1.0
    return out


def plane_curve(scene: Any, point: np.ndarray, normal: np.ndarray,
           arc: np.ndarray | None, count: int = 200) -> np.ndarray:
    """Points along the plane's intersection with the sphere (the arc, for an opening)."""
    c = scene.centre
    h = float(dot(point - c, normal))
    r = math.sqrt(max(scene.radius**2 - h * h, 0.0))
    base = c + h * normal
    # math's functions, point by point: numpy's array versions differ between CPUs
    if arc is None:
        u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= norm(u)
        v = np.cross(normal, u)
        t = [2 * math.pi * k / count for k in range(count)]
        return base + r * (np.outer([math.cos(x) for x in t], u) +
                           np.outer([math.sin(x) for x in t], v))
    a, b = arc[0] - base, arc[1] - base
    angle = math.acos(min(max(float(dot(a, b) / (norm(a) * norm(b))), -1.0), 1.0))
    t = np.linspace(0, 1, count)
    # slerp between the two corners on the circle
    s = math.sin(angle)
    weights = (np.array([math.sin((1 - x) * angle) for x in t]) / s)[:, None], \
        (np.array([math.sin(x * angle) for x in t]) / s)[:, None]
    return base + weights[0] * a + weights[1] * b
