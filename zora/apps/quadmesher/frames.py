"""From mesh to boards: the pavilion's wooden frames and their cut list.

Each quad of the mesh becomes a frame of four boards standing perpendicular on the
sphere: a board runs along a mesh edge, reaches ``board_depth`` inwards along the
sphere's radii, and is ``board_thickness`` thick towards the inside of its quad. Frames
below the floor and inside the window openings are left out, as in the paper's pavilion.
The ends of each board are mitred at half the corner angle of its quad.
"""

from __future__ import annotations

import csv
import io
import os
from typing import Any

import numpy as np

from zora.io.atomic import write_text_atomic
from zora.io.exporters import register_exporter
from zora.io.geometry import Layer, Mesh

_BOX = [(0, 1, 2, 3), (7, 6, 5, 4), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0)]


def kept_faces(mesher: Any) -> tuple[np.ndarray, np.ndarray]:
    """Node positions and the faces that become frames (not below the floor, not in an
    opening)."""
    pos, faces = mesher.mesh_geometry()
    scene = mesher.scene()
    centroid = pos[faces].mean(axis=1)
    keep = centroid[:, 2] > scene.floor_z
    for corners in scene.openings:
        inside = np.ones(len(faces), dtype=bool)
        mid = corners.mean(axis=0) - scene.centre
        for m in range(4):
            a, b = corners[m] - scene.centre, corners[(m + 1) % 4] - scene.centre
            n = np.cross(a, b)
            n *= np.sign(n @ mid)
            inside &= (centroid - scene.centre) @ n > 0
        keep &= ~inside
    return pos, faces[keep]


def boards(mesher: Any, depth: float, thickness: float) -> list[dict[str, Any]]:
    """Every board: its frame, corners (8, 3) in metres, length, end angles."""
    pos, faces = kept_faces(mesher)
    centre = mesher.scene().centre
    out = []
    for frame, face in enumerate(faces):
        p = pos[face]
        mid = p.mean(axis=0)
        for k in range(4):
            a, b = p[k], p[(k + 1) % 4]
            na, nb = (a - centre) / np.linalg.norm(a - centre), (b - centre) / np.linalg.norm(
                b - centre)
            along = (b - a) / np.linalg.norm(b - a)
            radial = (na + nb) / np.linalg.norm(na + nb)
            inward = np.cross(radial, along)
            if inward @ (mid - (a + b) / 2) < 0:
                inward = -inward
            outer = [a, b, b - depth * nb, a - depth * na]
            corners = np.array(outer + [c + thickness * inward for c in outer])

            def corner_angle(v: np.ndarray, u: np.ndarray, w: np.ndarray) -> float:
                x, y = u - v, w - v
                return float(np.degrees(np.arccos(np.clip(
                    x @ y / (np.linalg.norm(x) * np.linalg.norm(y)), -1, 1))))

            angle_a = corner_angle(a, b, p[(k - 1) % 4])
            angle_b = corner_angle(b, a, p[(k + 2) % 4])
            out.append({"frame": frame, "board": k, "corners": corners,
                        "length": float(np.linalg.norm(b - a)), "depth": depth,
                        "thickness": thickness, "mitre_start_deg": angle_a / 2,
                        "mitre_end_deg": angle_b / 2})
    return out


def frame_layers(model: Any) -> list[Layer]:
    mesher = model.find("mesher")
    layer = Layer("FRAMES")
    for board in boards(mesher, mesher.board_depth, mesher.board_thickness):
        layer.meshes.append(Mesh(board["corners"], list(_BOX)))
    return [layer]


def write_frames_obj(model: Any, path: str | os.PathLike[str]) -> None:
    from zora.io.exporters.objfile import write_obj_layers

    write_obj_layers(frame_layers(model), path, "zora QuadMesher frames")


def write_frames_dxf(model: Any, path: str | os.PathLike[str]) -> None:
    from zora.io.exporters.dxffile import write_dxf_layers

    write_dxf_layers(frame_layers(model), path)


def write_frames_3dm(model: Any, path: str | os.PathLike[str]) -> None:
    from zora.io.exporters.rhinofile import write_3dm_layers

    write_3dm_layers(frame_layers(model), path)


def write_cutlist(model: Any, path: str | os.PathLike[str]) -> None:
    """One row per board: frame, board, length, depth, thickness (m), mitre angles (deg)."""
    mesher = model.find("mesher")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "board", "length_m", "depth_m", "thickness_m", "mitre_start_deg",
                "mitre_end_deg"])
    for b in boards(mesher, mesher.board_depth, mesher.board_thickness):
        w.writerow([b["frame"], b["board"], f"{b['length']:.4f}", f"{b['depth']:.4f}",
                    f"{b['thickness']:.4f}", f"{b['mitre_start_deg']:.2f}",
                    f"{b['mitre_end_deg']:.2f}"])
    write_text_atomic(path, buf.getvalue())


def _is_quadmesher(model: Any) -> bool:
    return model.find("mesher") is not None and model.find("scene") is not None


for _name, _writer, _text in (
        ("frames-obj", write_frames_obj, "QuadMesher: the wooden frames as OBJ"),
        ("frames-dxf", write_frames_dxf, "QuadMesher: the wooden frames as DXF"),
        ("frames-3dm", write_frames_3dm, "QuadMesher: the wooden frames as 3DM"),
        ("cutlist", write_cutlist, "QuadMesher: one row per board for the CNC step")):
    register_exporter(_name, _writer, _text, applies=_is_quadmesher)
