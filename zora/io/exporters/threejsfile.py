"""three.js JSON (Object Format 4): a scene that ``THREE.ObjectLoader`` reads, as Design
Explorer's 3D viewer (Spectacles) wants for a sweep's ``threeD`` column.

Meshes are indexed triangle geometries, line segments line geometries, one coloured
material per layer, the scene turned from ZORA's z-up to three.js's y-up.
"""

from __future__ import annotations

import json
import os
import uuid
from typing import Any

import numpy as np

from zora.io.atomic import write_text_atomic
from zora.io.exporters.glbfile import Z_UP_TO_Y_UP, triangles
from zora.io.geometry import Layer, extract, layer_colors
from zora.model import Model


def scene(layers: list[Layer], name: str) -> dict[str, Any]:
    """The three.js JSON of layers of geometry (positions in metres)."""
    ids = iter(uuid.UUID(int=k) for k in range(1, 1 << 30))  # stable uuids: same file
    geometries: list[dict[str, Any]] = []
    materials: list[dict[str, Any]] = []
    children: list[dict[str, Any]] = []
    matrix = Z_UP_TO_Y_UP.T.ravel().tolist()  # three.js matrices are column-major

    def geometry(positions: np.ndarray, index: np.ndarray | None) -> str:
        gid = str(next(ids))
        data: dict[str, Any] = {"attributes": {"position": {
            "itemSize": 3, "type": "Float32Array", "normalized": False,
            "array": [round(float(x), 6) for x in positions.ravel()]}}}
        if index is not None:
            data["index"] = {"type": "Uint32Array", "array": index.ravel().tolist()}
        geometries.append({"uuid": gid, "type": "BufferGeometry", "data": data})
        return gid

    for layer, rgb in zip(layers, layer_colors(layers), strict=True):
        colour = (rgb[0] << 16) | (rgb[1] << 8) | rgb[2]
        surface, line = str(next(ids)), str(next(ids))
        materials.append({"uuid": surface, "type": "MeshLambertMaterial", "color": colour,
                          "side": 2, "name": layer.name})
        materials.append({"uuid": line, "type": "LineBasicMaterial", "color": colour,
                          "name": layer.name})
        for k, mesh in enumerate(layer.meshes):
            gid = geometry(np.asarray(mesh.vertices, float), triangles(mesh.faces))
            children.append({"uuid": str(next(ids)), "type": "Mesh", "geometry": gid,
                             "material": surface, "matrix": matrix,
                             "name": mesh.name or f"{layer.name} {k + 1}",
                             "userData": dict(mesh.attributes)})
        segments = layer.line_array()
        if len(segments):
            gid = geometry(segments.reshape(-1, 3), None)
            children.append({"uuid": str(next(ids)), "type": "LineSegments", "geometry": gid,
                             "material": line, "matrix": matrix,
                             "name": f"{layer.name} lines"})
    return {"metadata": {"version": 4.5, "type": "Object", "generator": "zora"},
            "geometries": geometries, "materials": materials,
            "object": {"uuid": str(uuid.UUID(int=0)), "type": "Scene", "name": name,
                       "children": children}}


def write_threejs(model: Model, path: str | os.PathLike[str]) -> None:
    """Write the model's meshes and lines as a three.js JSON scene."""
    write_threejs_layers(extract(model), path, model.name)


def write_threejs_layers(layers: list[Layer], path: str | os.PathLike[str], name: str) -> None:
    """Write layers of geometry as a three.js JSON scene."""
    write_text_atomic(path, json.dumps(scene(layers, name), separators=(",", ":")) + "\n")
