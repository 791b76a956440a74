"""glTF 2.0 binary (.glb) for web viewers, written with trimesh.

Meshes become triangle meshes (quads split on a diagonal), each named mesh its own node
(a board, a column), line segments line primitives, each layer in its colour. glTF is
y-up: the file holds the model turned from ZORA's z-up, so it stands upright in a viewer.
"""

from __future__ import annotations

import os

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
    data = scene.export(file_type="glb")
    write_atomic(path, lambda stream: stream.write(data))
