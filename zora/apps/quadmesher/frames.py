"""From mesh to boards: the pavilion's frames as solids, for CAD and for the cut list.

Each quad of the mesh that is built (not below the floor, not inside a window opening,
as in the paper's pavilion) is a frame of four boards; ``boards.py`` holds their
geometry. Every board has one id (``F<frame>-<side>``) that names it in every file: an
object name and user text in 3DM, a group in OBJ, a block with an ``ID`` attribute in
DXF, a row of the cut list and an outline on the cutting sheets.
"""

from __future__ import annotations

import csv
import io
import os
from typing import Any

import numpy as np

from zora.apps.quadmesher.boards import END, START, Board, all_boards
from zora.apps.quadmesher.scene import inside_opening
from zora.io.atomic import write_text_atomic
from zora.io.exporters import register_exporter
from zora.io.exporters.rhinofile import RHINO_OPTION
from zora.io.geometry import Layer, Mesh

FRAMES_COLOR = (176, 122, 62)  # wood


def kept_faces(mesher: Any) -> tuple[np.ndarray, np.ndarray]:
    """Node positions and the faces that become frames (not below the floor, not in an
    opening)."""
    pos, faces = mesher.mesh_geometry()
    return pos, faces[frame_mask(mesher, pos, faces)]


def frame_mask(mesher: Any, pos: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Which of ``faces`` (F, 4) over ``pos`` become frames: not below the floor, not in
    an opening."""
    scene = mesher.scene()
    centroid = pos[faces].mean(axis=1)
    keep = centroid[:, 2] > scene.floor_z
    for corners in scene.openings:
        keep &= ~inside_opening(centroid - scene.centre, corners, scene.centre)
    return keep


def model_boards(model: Any) -> list[Board]:
    """Every board of a QuadMesher model, from its mesher's board depth and thickness."""
    mesher = model.find("mesher")
    pos, faces = kept_faces(mesher)
    return all_boards(pos, faces, mesher.scene().centre, mesher.board_depth,
                      mesher.board_thickness)


def board_attributes(board: Board) -> dict[str, str]:
    """What a CAD user reads on a board: the cut list's row, as text."""
    return {"id": board.id, "frame": str(board.frame + 1), "side": str(board.side),
            "outer_length_m": f"{board.length_outer():.4f}",
            "inner_length_m": f"{board.length_inner():.4f}",
            "depth_m": f"{board.depth():.4f}", "thickness_m": f"{board.thickness():.4f}",
            "start_mitre_deg": f"{board.mitre_deg(START):.2f}",
            "end_mitre_deg": f"{board.mitre_deg(END):.2f}"}


def frame_layers(model: Any) -> list[Layer]:
    """One layer FRAMES with every board as a named closed mesh."""
    layer = Layer("FRAMES", color=FRAMES_COLOR)
    for board in model_boards(model):
        layer.meshes.append(Mesh(board.vertices, list(board.faces), board.id,
                                 board_attributes(board)))
    return [layer]


def write_frames_obj(model: Any, path: str | os.PathLike[str]) -> None:
    """Every board as a closed, outward-facing solid, one OBJ group per board id."""
    from zora.io.exporters.objfile import write_obj_layers

    write_obj_layers(frame_layers(model), path, "zora QuadMesher frames")


def write_frames_dxf(model: Any, path: str | os.PathLike[str]) -> None:
    """Every board as a polyface mesh in a block named by its id, layer FRAMES."""
    from zora.io.exporters.dxffile import write_dxf_layers

    write_dxf_layers(frame_layers(model), path)


def write_frames_3dm(model: Any, path: str | os.PathLike[str], rhino: int = 8) -> None:
    """Every board as a closed polysurface (solid) named by its id, with its cut list
    row as user text."""
    from zora.io.exporters.rhinofile import (
        add_layer,
        attributes,
        new_file,
        rhino_mesh,
        save_file,
        solid_brep,
    )

    f = new_file()
    index = add_layer(f, "FRAMES", FRAMES_COLOR)
    for layer in frame_layers(model):
        for mesh in layer.meshes:
            brep = solid_brep(mesh)
            attrs = attributes(index, mesh.name, mesh.attributes)
            if brep is not None:
                f.Objects.AddBrep(brep, attrs)
            else:  # pragma: no cover - rhino3dm refused the solid; keep the closed mesh
                f.Objects.AddMesh(rhino_mesh(mesh), attrs)
    save_file(f, path, rhino)


CUTLIST_COLUMNS = ("id", "frame", "side", "outer_length_m", "inner_length_m", "depth_m",
                   "thickness_m", "start_mitre_deg", "end_mitre_deg", "start_face_deg",
                   "end_face_deg", "volume_m3")


def write_cutlist(model: Any, path: str | os.PathLike[str]) -> None:
    """One row per board, measured on the board's solid: id, frame, side; outer and
    inner top length, depth along the radius, thickness (m); the mitre at each end (deg,
    between the end cut and the outer face; 45 at a square corner); the outer face's
    corner angle at each end (deg, under 90 as the radii converge); volume (m^3)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CUTLIST_COLUMNS)
    for b in model_boards(model):
        row = {**board_attributes(b), "start_face_deg": f"{b.face_angle_deg(START):.2f}",
               "end_face_deg": f"{b.face_angle_deg(END):.2f}",
               "volume_m3": f"{b.volume():.7f}"}
        w.writerow([row[c] for c in CUTLIST_COLUMNS])
    write_text_atomic(path, buf.getvalue())


def is_quadmesher(model: Any) -> bool:
    """Whether ``model`` is a QuadMesher (has a mesher and a scene)."""
    return model.find("mesher") is not None and model.find("scene") is not None



register_exporter("frames-obj", write_frames_obj,
                  "QuadMesher: the boards as solids, a group each", applies=is_quadmesher)
register_exporter("frames-dxf", write_frames_dxf,
                  "QuadMesher: the boards as solids, a block each", applies=is_quadmesher)
register_exporter("frames-3dm", write_frames_3dm, "QuadMesher: the boards as named solids",
                  applies=is_quadmesher, options=(RHINO_OPTION,))
register_exporter("cutlist", write_cutlist, "QuadMesher: one row per board for the CNC step",
                  applies=is_quadmesher, suffix=".csv")
