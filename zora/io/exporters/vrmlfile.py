"""VRML97, as the Groningen Twister exported it: boxes for particles, lines, faces."""

from __future__ import annotations

import os

import numpy as np

from zora.io.atomic import write_text_atomic
from zora.io.geometry import extract
from zora.model import Model

BOX = 0.05  # edge of the box drawn for a particle (m)


def _coords(points: np.ndarray) -> str:
    return ", ".join(f"{x!r} {y!r} {z!r}" for x, y, z in points.tolist())


def write_vrml(model: Model, path: str | os.PathLike[str]) -> None:
    """A VRML97 scene: one named grouping node per layer.

    The grouping node is an identity ``Transform``, not a ``Group``: VTK's importer (the
    one ParaView reads VRML with) gives a Shape directly inside a Group an uninitialised
    matrix, so the whole layer vanished or flew off there."""
    out = ["#VRML V2.0 utf8", f"# zora model {model.name}, units: metres"]
    for layer in extract(model):
        out.append(f"DEF {_vrml_name(layer.name)} Transform {{ children [")
        for x, y, z in layer.point_array().tolist():
            out.append(f"  Transform {{ translation {x!r} {y!r} {z!r} children "
                       f"Shape {{ geometry Box {{ size {BOX} {BOX} {BOX} }} }} }}")
        segments = layer.line_array()
        if len(segments):
            index = ", ".join(f"{2 * i}, {2 * i + 1}, -1" for i in range(len(segments)))
            out.append("  Shape { geometry IndexedLineSet { coord Coordinate { point [ "
                       f"{_coords(segments.reshape(-1, 3))} ] }} coordIndex [ {index} ] }} }}")
        for mesh in layer.meshes:
            index = ", ".join(", ".join(str(i) for i in f) + ", -1" for f in mesh.faces)
            out.append("  Shape { geometry IndexedFaceSet { solid FALSE coord Coordinate { "
                       f"point [ {_coords(mesh.vertices)} ] }} coordIndex [ {index} ] }} }}")
        out.append("] }")
    write_text_atomic(path, "\n".join(out) + "\n")


def _vrml_name(name: str) -> str:
    cleaned = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return cleaned if cleaned and not cleaned[0].isdigit() else f"L_{cleaned}"
