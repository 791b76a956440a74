"""glTF 2.0 binary (.glb) for web viewers, written with trimesh.

Meshes become triangle meshes (quads split on a diagonal), each named mesh its own node
(a board, a column), line segments line primitives, each layer in its colour. glTF is
y-up: the file holds the model turned from ZORA's z-up, so it stands upright in a viewer.
"""

from __future__ import annotations

import json
import os
import struct

import numpy as np

from zora.io.atomic import write_atomic
from zora.io.geometry import Layer, extract, layer_colors
from zora.model import Model

# z-up (ZORA, CAD) to y-up (glTF): x stays, y = z, z = -y
Z_UP_TO_Y_UP = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], float)


def triangles(faces: list[tuple[int, ...]]) -> np.ndarray:
    """Polygon faces fanned into triangles (T, 3), keeping their orientation."""
    out = [(f[0], f[k], f[k + 1]) for f in faces for k in range(1, len(f) - 1)]
    return np.asarray(out, dtype=np.int64).reshape(-1, 3)


def write_glb(model: Model, path: str | os.PathLike[str]) -> None:
    """Write the model's meshes and lines as one glTF binary file."""
    write_glb_layers(extract(model), path)


def write_glb_layers(layers: list[Layer], path: str | os.PathLike[str]) -> None:
    """Write layers of geometry as glTF binary: a node per mesh, one for each layer's
    points-and-lines."""
    import trimesh

    scene = trimesh.Scene()
    names: set[str] = set()

    def unique(name: str) -> str:
        base, k = name, 1
        while name in names:
            k += 1
            name = f"{base}.{k}"
        names.add(name)
        return name

    for layer, rgb in zip(layers, layer_colors(layers), strict=True):
        colour = np.array([*rgb, 255], dtype=np.uint8)
        for k, mesh in enumerate(layer.meshes):
            tri = trimesh.Trimesh(np.asarray(mesh.vertices, float), triangles(mesh.faces),
                                  process=False)
            tri.visual.face_colors = np.tile(colour, (len(tri.faces), 1))
            tri.metadata["extras"] = dict(mesh.attributes)
            name = unique(mesh.name or f"{layer.name} {k + 1}")
            scene.add_geometry(tri, geom_name=name, node_name=name, transform=Z_UP_TO_Y_UP)
        segments = layer.line_array()
        if len(segments):
            path3d = trimesh.load_path(segments)
            path3d.colors = np.tile(colour, (len(path3d.entities), 1))
            name = unique(f"{layer.name} lines")
            scene.add_geometry(path3d, geom_name=name, node_name=name,
                               transform=Z_UP_TO_Y_UP)
    if not scene.geometry:
        raise ValueError(f"{path}: the model has no meshes or lines to write as glTF")
    data = with_buffer_targets(scene.export(file_type="glb"))
    write_atomic(path, lambda stream: stream.write(data))


#: bufferView.target: vertex attributes (ARRAY_BUFFER) and indices (ELEMENT_ARRAY_BUFFER)
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
#: a GLB chunk's type: "JSON" read as a little-endian uint32
JSON_CHUNK = 0x4E4F534A


def with_buffer_targets(glb: bytes) -> bytes:
    """The glTF binary ``glb`` with every buffer view that its meshes' vertex attributes
    or indices read marked by its ``target``, as the glTF spec asks of such views (the
    Khronos validator hints BUFFER_VIEW_TARGET_MISSING at each one trimesh leaves out,
    and a loader then guesses the GPU buffer kind); nothing else changes."""
    magic, version, _ = struct.unpack_from("<4sII", glb, 0)
    size, kind = struct.unpack_from("<II", glb, 12)
    if magic != b"glTF" or version != 2 or kind != JSON_CHUNK:
        raise ValueError("not a glTF 2.0 binary with its JSON chunk first")
    doc = json.loads(glb[20:20 + size])
    views, accessors = doc.get("bufferViews", []), doc.get("accessors", [])
    for mesh in doc.get("meshes", []):
        for primitive in mesh.get("primitives", []):
            used = [(a, ARRAY_BUFFER) for a in primitive.get("attributes", {}).values()]
            if "indices" in primitive:
                used.append((primitive["indices"], ELEMENT_ARRAY_BUFFER))
            for accessor, target in used:
                view = accessors[accessor].get("bufferView")
                if view is not None:
                    views[view]["target"] = target
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)  # chunks are 4-byte aligned, JSON padded with spaces
    rest = glb[20 + size:]
    head = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + len(rest))
    return head + struct.pack("<II", len(text), JSON_CHUNK) + text + rest
