"""The peer that ``benchmarks/quality.py --peers`` runs beside the QuadMesher, on the same
scenes in the same run, each on a fine triangulated sphere of the scene's radius:
Instant Meshes (Jakob et al. 2015, the ``pynanoinstantmeshes`` build of it) and
QuadriFlow (Huang et al. 2018, ``pyquadriflow``, the build Blender's quad remesher uses),
both in ``pip install .[bench]``. Neither knows of the floor or the openings (they take
no feature lines on a closed surface), so they show how even a quad mesh of the sphere
alone can be; the QuadMesher also has to follow those lines.

QuadriFlow keeps a mesh's boundaries, so it was also given the sphere cut along the
lines (the floor and every opening's sides, the part below the floor and inside the
openings taken out): on the six-window scene generated-1-1 it came out at CV 0.30-0.33
and 10-12 degrees, and closed two of its seven boundary loops (Euler characteristic -3
for the cut surface's -5), so it is not run here.

gmsh's quasi-structured quads (4.15, with the lines embedded in an OpenCASCADE sphere)
were tried for a peer that follows the lines: CV 0.26-0.32 at the target edge length on
the six-window scene, and its frontal-Delaunay-for-quads mesher crashed on the sphere's
periodic surface, so it is not run here.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
import types
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from zora.apps.quadmesher.metrics import alignment, corner_deviation
from zora.apps.quadmesher.topology import QuadMesh, face_edges

#: Instant Meshes' smoothing passes: 2 is its best on the pavilion, the lantern and three
#: generated scenes (CV to within 0.001 and 0.05 degrees better than none, the same with
#: 5; its intrinsic mode was worse, CV 0.113-0.163 and 8.8-11 degrees)
SMOOTHING = 2


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence what C++ code prints to the process's standard output."""
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def quad_figures(scene: Any, edge_length: float, pos: np.ndarray,
                 faces: np.ndarray) -> dict[str, Any]:
    """The QuadMesher's measures (``metrics.measure``) of any quad mesh of the scene's
    sphere: ``pos`` (N, 3) m, ``faces`` (F, 4) node indices, ``edge_length`` the target (m)."""
    edges = face_edges(faces)
    lengths = np.linalg.norm(pos[edges[:, 1]] - pos[edges[:, 0]], axis=1)
    mesh = QuadMesh(faces.tolist())
    lined = alignment(types.SimpleNamespace(scene=lambda: scene, edge_length=edge_length),
                      pos, edges)
    return {"faces": len(faces), "closed": not mesh.problems() and mesh.euler() == 2,
            "cv": float(lengths.std() / lengths.mean()),
            "dev": float(corner_deviation(pos[faces]).mean()),
            "edge": float(lengths.mean() / edge_length - 1.0),
            "floor": lined["floor_alignment"], "opening": lined["opening_alignment_min"]}


def sphere(scene: Any) -> tuple[np.ndarray, np.ndarray]:
    """The fine triangulated sphere both peers remesh: vertices (N, 3) m, triangles (T, 3)."""
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=5, radius=scene.radius)
    return mesh.vertices + scene.centre, mesh.faces


def at_edge_length(scene: Any, edge_length: float, count: float,
                   remesh: Callable[[int], tuple[Any, Any]]) -> dict[str, Any]:
    """A peer's figures (``quad_figures``) at ``edge_length`` (m) and its seconds per run:
    ``remesh(count)`` gives (nodes, quads) for about ``count`` of what it is asked for;
    a second run corrects the count by the first's mean edge, so every mesher is judged
    at the same edge length."""
    start = time.perf_counter()
    for _ in range(2):
        with _quiet():
            v, f = remesh(round(count))
        pos, faces = np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)
        row = quad_figures(scene, edge_length, pos, faces)
        count *= (1.0 + row["edge"]) ** 2
    row["s"] = (time.perf_counter() - start) / 2
    return row


def instant_meshes(scene: Any, edge_length: float) -> dict[str, Any]:
    """Instant Meshes' pure-quad remesh of the scene's sphere at ``edge_length`` (m): its
    figures and seconds (``at_edge_length``; it is asked for a vertex count)."""
    import pynanoinstantmeshes

    v, t = sphere(scene)
    verts, tris = v.astype(np.float32), t.astype(np.uint32)
    # its pure quads are its quad-dominant mesh subdivided once: a quarter of the count
    count = 4.0 * math.pi * scene.radius ** 2 / (2.0 * edge_length) ** 2
    return at_edge_length(scene, edge_length, count, lambda n: pynanoinstantmeshes.remesh(
        verts, tris, n, deterministic=True, smooth_iter=SMOOTHING))


def quadriflow(scene: Any, edge_length: float) -> dict[str, Any]:
    """QuadriFlow's quad remesh of the scene's sphere at ``edge_length`` (m), seed 0 (the
    same mesh every run): its figures and seconds (``at_edge_length``; it is asked for a
    face count)."""
    from pyQuadriFlow.pyQuadriFlow import pyquadriflow

    v, t = sphere(scene)
    verts, tris = v.tolist(), t.tolist()

    def remesh(n: int) -> tuple[Any, Any]:
        # arguments: faces, seed, vertices, triangles, then its flags: sharp, boundary,
        # adaptive, aggressive SAT, minimum-cost flow
        out = pyquadriflow(n, 0, verts, tris, False, True, False, False, False)
        return out["vertices"], out["faces"]

    count = 4.0 * math.pi * scene.radius ** 2 / edge_length ** 2
    return at_edge_length(scene, edge_length, count, remesh)


#: the peers ``benchmarks/quality.py --peers`` runs, by name
PEERS = {"Instant Meshes": instant_meshes, "QuadriFlow": quadriflow}
