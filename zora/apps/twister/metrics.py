"""The Twister's measures: clearance, tilt, the carried share of the slab, economy."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from zora.apps.twister.nearest import k_nearest
from zora.physics.repellers import nearest_on_segments

COVERING_DENSITY = 1.2092  # thinnest covering of the plane by equal circles (Kershner)


def _distance_to_lines(points: np.ndarray, lines: list[np.ndarray],
                       closed: bool) -> np.ndarray:
    """(N, L) horizontal distance of each point to each polyline (m)."""
    out = np.full((len(points), len(lines)), np.inf)
    for k, line in enumerate(lines):
        pts = np.vstack([line, line[:1]]) if closed else line
        d, _ = nearest_on_segments(points, pts[:-1], pts[1:])
        out[:, k] = d.min(axis=1)
    return out


def circles_over(points: np.ndarray, centres: np.ndarray, radii: np.ndarray,
                 k: int) -> tuple[np.ndarray, np.ndarray]:
    """For plan points (N, 2): the indices (N, k) of the k nearest circle centres, nearest
    first, and whether each point lies inside each of those circles (N, k)."""
    dist, idx = k_nearest(points, centres, min(k, len(centres)))
    return idx, dist <= radii[idx]


def column_table(model: Any) -> dict[str, np.ndarray]:
    """Per column: uid, top and foot positions (m), diameter (m), tilt (deg), bearing
    radius (m)."""
    swarm = model.find("swarm")
    cols, top_rows, foot_rows = swarm.column_list()
    pos = model.world.bodies.col("pos")
    top, foot = pos[top_rows], pos[foot_rows]
    d = np.array([c.diameter for c in cols])
    axis = top - foot
    tilt = np.degrees(np.arctan2(np.linalg.norm(axis[:, :2], axis=1), np.abs(axis[:, 2])))
    return {"id": np.array([c.uid for c in cols], dtype=np.int64), "top": top, "foot": foot,
            "diameter": d, "tilt_deg": tilt,
            "bearing_radius": swarm.bearing_radius_per_diameter * d}


def measure(model: Any, spacing: float = 0.25) -> dict[str, Any]:
    """The metrics of the current state (zero violations and >= 98 % carried are the aims)."""
    habitat = model.find("habitat").plan()
    swarm = model.find("swarm")
    t = column_table(model)
    n = len(t["id"])
    d = t["diameter"]
    top, foot = t["top"][:, :2], t["foot"][:, :2]
    violations = {"path": 0, "edge": 0, "overlap": 0, "tilt": 0}
    if n:
        if habitat.paths:
            dist = _distance_to_lines(foot, [p.centreline for p in habitat.paths], False)
            need = np.array([p.width / 2 for p in habitat.paths])[None] + d[:, None] / 2
            violations["path"] = int(np.any(dist < need, axis=1).sum())
        edges = _distance_to_lines(top, [habitat.outline, *habitat.openings], True)
        if habitat.joints:
            edges = np.hstack([edges, _distance_to_lines(top, habitat.joints, False)])
        near_edge = np.any(edges < d[:, None] / 2, axis=1) | ~habitat.on_slab(top)
        violations["edge"] = int(near_edge.sum())
        overlapping = set()
        for pts in (top, foot):
            for i, j in cKDTree(pts).query_pairs(float(d.max())):
                if np.linalg.norm(pts[i] - pts[j]) < (d[i] + d[j]) / 2:
                    overlapping.update((i, j))
        violations["overlap"] = len(overlapping)
        violations["tilt"] = int((t["tilt_deg"] > swarm.max_tilt_deg + 1e-9).sum())
    samples = habitat.sample(spacing)
    carried = 0.0
    if n and len(samples):
        _, inside = circles_over(samples, top, t["bearing_radius"], 12)
        carried = float(np.any(inside, axis=1).mean())
    area = habitat.area()
    r_max = swarm.bearing_radius_per_diameter * swarm.max_diameter
    bound = COVERING_DENSITY * area / (math.pi * r_max**2)
    return {
        "columns": n,
        "slab_area_m2": area,
        "carried_share": carried,
        "covering_bound": bound,
        "economy": n / bound,
        "violations": sum(violations.values()),
        "path_violations": violations["path"],
        "edge_violations": violations["edge"],
        "overlap_violations": violations["overlap"],
        "tilt_violations": violations["tilt"],
        "max_tilt_deg": float(t["tilt_deg"].max()) if n else 0.0,
        "mean_diameter_m": float(d.mean()) if n else 0.0,
    }
