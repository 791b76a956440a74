"""Exports of the QuadMesher: the closed quad mesh for CAD, COMPAS, the web and BIM.

The mesh's CAD layers are MESH (the quads, one polygon mesh) and EDGES (the mesh's edges
as lines); the physics' spokes to the centre and the quads' diagonals are construction,
not design, and stay out. ``frames.py`` writes the boards, ``sheetfiles.py`` the sheets.
"""

from __future__ import annotations

import json
import os
import uuid
from typing import Any

import numpy as np

from zora.apps.quadmesher.frames import (
    board_attributes,
    frame_layers,
    frame_mask,
    is_quadmesher,
    model_boards,
)
from zora.io.atomic import write_text_atomic
from zora.io.exporters import register_exporter
from zora.io.exporters.rhinofile import RHINO_OPTION
from zora.io.geometry import Layer, Mesh

MESH_COLOR = (31, 119, 180)
EDGE_COLOR = (40, 40, 40)


def mesh_layers(model: Any, frames: bool = False) -> list[Layer]:
    """Layers MESH (the quads) and EDGES (their sides); with ``frames`` also FRAMES."""
    pos, faces = model.find("mesher").mesh_geometry()
    mesh = Layer("MESH", color=MESH_COLOR)
    mesh.meshes.append(Mesh(pos, [tuple(f) for f in faces.tolist()], "pavilion mesh"))
    edges = Layer("EDGES", color=EDGE_COLOR)
    pairs = np.sort(np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2), 1)
    pairs = np.unique(pairs, axis=0)
    edges.lines.append(np.stack([pos[pairs[:, 0]], pos[pairs[:, 1]]], axis=1))
    layers = [mesh, edges]
    if frames:
        layers.extend(frame_layers(model))
    return layers


def write_mesh_obj(model: Any, path: str | os.PathLike[str]) -> None:
    """The mesh as OBJ: one vertex per node, one quad face per mesh, nothing else."""
    pos, faces = model.find("mesher").mesh_geometry()
    lines = [f"# zora QuadMesher, {len(pos)} nodes, {len(faces)} quads, metres",
             "o pavilion_mesh"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in pos.tolist()]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces.tolist()]
    write_text_atomic(path, "\n".join(lines) + "\n")


def write_mesh_dxf(model: Any, path: str | os.PathLike[str]) -> None:
    """Layers MESH (a polyface mesh of the quads) and EDGES (lines), in metres."""
    from zora.io.exporters.dxffile import write_dxf_layers

    layers = mesh_layers(model)
    layers[0].meshes[0] = Mesh(layers[0].meshes[0].vertices, layers[0].meshes[0].faces)
    write_dxf_layers(layers, path)


def write_mesh_3dm(model: Any, path: str | os.PathLike[str], rhino: int = 8) -> None:
    """Layers MESH (one quad mesh) and EDGES (lines), in metres."""
    from zora.io.exporters.rhinofile import write_3dm_layers

    write_3dm_layers(mesh_layers(model), path, version=rhino)


def write_mesh_glb(model: Any, path: str | os.PathLike[str]) -> None:
    """The mesh, its edges and every board (a node named by its id) as glTF binary."""
    from zora.io.exporters.glbfile import write_glb_layers

    write_glb_layers(mesh_layers(model, frames=True), path)


def compas_mesh(model: Any) -> dict[str, Any]:
    """The quad mesh as COMPAS 2 data (``compas.datastructures.Mesh``): vertices with
    x, y, z (m); faces with ``built`` (a frame is made of it) and its frame number."""
    mesher = model.find("mesher")
    pos, faces = mesher.mesh_geometry()
    built = frame_mask(mesher, pos, faces)
    frame = np.cumsum(built)  # frames are numbered in face order
    vertex = {str(i): {"x": x, "y": y, "z": z} for i, (x, y, z) in enumerate(pos.tolist())}
    face = {str(k): f for k, f in enumerate(faces.tolist())}
    facedata = {str(k): ({"built": True, "frame": int(frame[k])} if built[k] else
                         {"built": False}) for k in range(len(faces))}
    name = model.name
    return {
        "dtype": "compas.datastructures/Mesh",
        "data": {"attributes": {"name": name, "units": "m"},
                 "default_vertex_attributes": {"x": 0.0, "y": 0.0, "z": 0.0},
                 "default_edge_attributes": {},
                 "default_face_attributes": {"built": False},
                 "vertex": vertex, "face": face, "facedata": facedata, "edgedata": {},
                 "max_vertex": len(pos) - 1, "max_face": len(faces) - 1},
        "inheritance": [],
        "name": name,
        "guid": str(uuid.uuid5(uuid.NAMESPACE_URL, f"zora:{name}:{len(pos)}:{len(faces)}")),
    }


def write_compas(model: Any, path: str | os.PathLike[str]) -> None:
    """COMPAS JSON that ``compas.json_load`` reads as a ``compas.datastructures.Mesh``."""
    write_text_atomic(path, json.dumps(compas_mesh(model)) + "\n")


def write_boards_ifc(model: Any, path: str | os.PathLike[str]) -> None:
    """IFC 4: every board an ``IfcMember`` of wood (a closed faceted solid, named and
    tagged by its id) with its cut list row in the property set ``ZORA_Board``."""
    from zora.io.exporters.ifcfile import IfcModel

    ifc = IfcModel(model.name, "pavilion")
    for b in model_boards(model):
        member = ifc.solid("IfcMember", b.id, b.vertices, list(b.faces), "wood", tag=b.id,
                           predefined="PLATE")
        values = board_attributes(b)
        ifc.properties(member, "ZORA_Board", {
            "Id": b.id, "Frame": b.frame + 1, "Side": b.side,
            **{k: float(v) for k, v in values.items()
               if k not in ("id", "frame", "side")}})
    ifc.write(path)


register_exporter("obj", write_mesh_obj, "QuadMesher: the closed quad mesh",
                  applies=is_quadmesher)
register_exporter("dxf", write_mesh_dxf, "QuadMesher: the quad mesh (MESH) and edges (EDGES)",
                  applies=is_quadmesher)
register_exporter("3dm", write_mesh_3dm, "QuadMesher: the quad mesh (MESH) and edges (EDGES)",
                  applies=is_quadmesher, options=(RHINO_OPTION,))
register_exporter("glb", write_mesh_glb, "QuadMesher: the mesh and every board, for the web",
                  applies=is_quadmesher)
register_exporter("compas", write_compas,
                  "QuadMesher: COMPAS JSON (compas.datastructures.Mesh, all quads)",
                  applies=is_quadmesher, suffix=".json")
register_exporter("ifc", write_boards_ifc, "QuadMesher: every board an IfcMember (IFC 4)",
                  applies=is_quadmesher)


def write_mesh_threejs(model: Any, path: str | os.PathLike[str]) -> None:
    """The mesh and its edges as a three.js JSON scene."""
    from zora.io.exporters.threejsfile import write_threejs_layers

    write_threejs_layers(mesh_layers(model), path, model.name)


register_exporter("threejs", write_mesh_threejs, "QuadMesher: the mesh as a three.js scene",
                  applies=is_quadmesher, suffix=".json")
