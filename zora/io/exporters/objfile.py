"""Wavefront OBJ: vertices, line elements and faces, one group per layer.

Points and the ends of line segments share their vertices (a net's springs index the
net's particles, so importers see one connected net); a named mesh (a board, a column)
is an object and group of its own, called by its name.
"""

from __future__ import annotations

import os

from zora.io.atomic import write_text_atomic
from zora.io.geometry import Layer, extract
from zora.model import Model


def write_obj(model: Model, path: str | os.PathLike[str]) -> None:
    """Points as vertices, relations as ``l`` lines, meshes as ``f`` faces (1-based)."""
    write_obj_layers(extract(model), path, f"zora model {model.name}")


def write_obj_layers(layers: list[Layer], path: str | os.PathLike[str], title: str) -> None:
    """Write layers of geometry as OBJ, one group per layer (and per named mesh)."""
    lines = [f"# {title}, units: metres"]
    shared: dict[tuple[float, float, float], int] = {}  # point -> its 1-based vertex
    count = 0

    def new_vertex(x: float, y: float, z: float) -> int:
        nonlocal count
        count += 1
        lines.append(f"v {x!r} {y!r} {z!r}")
        return count

    def vertex(x: float, y: float, z: float) -> int:
        if (x, y, z) not in shared:
            shared[(x, y, z)] = new_vertex(x, y, z)
        return shared[(x, y, z)]

    for layer in layers:
        lines.append(f"g {_name(layer.name)}")
        for x, y, z in layer.point_array().tolist():
            vertex(x, y, z)
        for a, b in layer.line_array().tolist():
            lines.append(f"l {vertex(*a)} {vertex(*b)}")
        for mesh in layer.meshes:
            if mesh.name:
                lines.append(f"o {_name(mesh.name)}")
                lines.append(f"g {_name(mesh.name)}")
            own = [new_vertex(*p) for p in mesh.vertices.tolist()]  # a solid of its own
            for face in mesh.faces:
                lines.append("f " + " ".join(str(own[i]) for i in face))
    write_text_atomic(path, "\n".join(lines) + "\n")


def _name(text: str) -> str:
    """An OBJ group or object name: no spaces."""
    return "_".join(text.split()) or "unnamed"
