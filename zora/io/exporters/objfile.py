"""Wavefront OBJ: vertices, line elements and faces, one group per layer."""

from __future__ import annotations

import os

from zora.io.atomic import write_text_atomic
from zora.io.geometry import Layer, extract
from zora.model import Model


def write_obj(model: Model, path: str | os.PathLike[str]) -> None:
    """Points as vertices, relations as ``l`` lines, meshes as ``f`` faces (1-based)."""
    write_obj_layers(extract(model), path, f"zora model {model.name}")


def write_obj_layers(layers: list[Layer], path: str | os.PathLike[str], title: str) -> None:
    """Write layers of geometry as OBJ, one group per layer."""
    lines = [f"# {title}, units: metres"]
    base = 0
    for layer in layers:
        lines.append(f"g {layer.name}")
        points = layer.point_array()
        for x, y, z in points.tolist():
            lines.append(f"v {x!r} {y!r} {z!r}")
        base += len(points)
        segments = layer.line_array()
        for (ax, ay, az), (bx, by, bz) in segments.tolist():
            lines.append(f"v {ax!r} {ay!r} {az!r}")
            lines.append(f"v {bx!r} {by!r} {bz!r}")
            lines.append(f"l {base + 1} {base + 2}")
            base += 2
        for mesh in layer.meshes:
            for x, y, z in mesh.vertices.tolist():
                lines.append(f"v {x!r} {y!r} {z!r}")
            for face in mesh.faces:
                lines.append("f " + " ".join(str(base + i + 1) for i in face))
            base += len(mesh.vertices)
    write_text_atomic(path, "\n".join(lines) + "\n")
