"""Rhino 3DM with rhino3dm: points, lines and meshes, one coloured layer per group.

A named mesh (a board) is an object of that name carrying its attributes as user text
(Rhino: Properties > Attribute User Text). Files are Rhino 8 by default; ``version=7``
writes a file Rhino 7 opens.
"""

from __future__ import annotations

import base64
import os
import struct
from collections.abc import Callable
from typing import Any

import rhino3dm

from zora.io.atomic import atomic_path
from zora.io.exporters.option import Option
from zora.io.geometry import Layer, Mesh, extract, layer_colors
from zora.model import Model

RHINO_VERSIONS = (7, 8)

#: openNURBS's ON_UNSET_VALUE as it is stored (a little-endian double)
_UNSET = struct.pack("<d", -1.23432101234321e+308)


#: the ``rhino`` export option (7 or 8) every 3DM writer takes
RHINO_OPTION = Option("rhino", int, 8, "the Rhino version to write", choices=RHINO_VERSIONS)


def write_3dm(model: Model, path: str | os.PathLike[str], rhino: int = 8) -> None:
    """Write the model's geometry as a Rhino file (version 7 or 8) in metres."""
    write_3dm_layers(extract(model), path, version=rhino)


def new_file() -> rhino3dm.File3dm:
    """An empty Rhino model in metres."""
    f = rhino3dm.File3dm()
    f.Settings.ModelUnitSystem = rhino3dm.UnitSystem.Meters
    return f


def add_layer(f: rhino3dm.File3dm, name: str, rgb: tuple[int, int, int]) -> int:
    """A layer in colour ``rgb``; returns its index."""
    layer = rhino3dm.Layer()
    layer.Name = name
    layer.Color = (*rgb, 255)
    return f.Layers.Add(layer)


def attributes(layer: int, name: str | None = None,
               user: dict[str, str] | None = None) -> rhino3dm.ObjectAttributes:
    """Object attributes on a layer, with a name and user text."""
    a = rhino3dm.ObjectAttributes()
    a.LayerIndex = layer
    if name:
        a.Name = name
    for key, value in (user or {}).items():
        a.SetUserString(key, str(value))
    return a


def rhino_mesh(mesh: Mesh) -> rhino3dm.Mesh:
    """A Rhino mesh of quads and triangles (n-gons fanned)."""
    rm = rhino3dm.Mesh()
    for x, y, z in mesh.vertices.tolist():
        rm.Vertices.AddPoint3d(x, y, z)  # double precision (Add keeps floats)
    for face in mesh.faces:
        if len(face) == 4:
            rm.Faces.AddFace(*face)
        elif len(face) == 3:
            rm.Faces.AddFace(face[0], face[1], face[2])
        else:
            for k in range(1, len(face) - 1):
                rm.Faces.AddFace(face[0], face[k], face[k + 1])
    rm.Normals.ComputeNormals()
    rm.Compact()
    return rm


def solid_brep(mesh: Mesh) -> rhino3dm.Brep | None:
    """A closed mesh of planar faces as a valid Rhino polysurface (openNURBS ``IsValid``,
    what Rhino's Check and SelBadObjects test), or None if rhino3dm cannot make one.

    ``Brep.CreateFromMesh`` leaves every edge's tolerance unset (ON_UNSET_VALUE), so
    Rhino counts the solid a bad object, and rhino3dm has no setter. The edges are the
    mesh's straight lines lying on the faces built through the same corners, so their
    tolerance is 0: it is set in the brep's own archive, where those unset values are
    exactly one per edge, and the brep read back is checked valid."""
    brep = rhino3dm.Brep.CreateFromMesh(rhino_mesh(mesh), True)
    if brep is None or brep.IsValid:
        return brep
    encoded = brep.Encode()
    data = base64.b64decode(encoded["data"])
    if data.count(_UNSET) != len(brep.Edges):
        return None
    encoded["data"] = base64.b64encode(data.replace(_UNSET, struct.pack("<d", 0.0))).decode()
    exact = rhino3dm.CommonObject.Decode(encoded)
    return exact if isinstance(exact, rhino3dm.Brep) and exact.IsValid else None


def save_file(f: rhino3dm.File3dm, path: str | os.PathLike[str], version: int = 8) -> None:
    """Write atomically as a Rhino ``version`` file."""
    if version not in RHINO_VERSIONS:
        raise ValueError(f"{path}: Rhino version {version} cannot be written "
                         f"(choose {' or '.join(map(str, RHINO_VERSIONS))})")
    with atomic_path(path) as tmp:
        if not f.Write(str(tmp), version):
            raise OSError(f"{path}: rhino3dm could not write the file")


def write_3dm_layers(layers: list[Layer], path: str | os.PathLike[str], version: int = 8,
                     extra: Callable[[rhino3dm.File3dm], Any] | None = None) -> None:
    """Write layers of geometry as a Rhino file in metres, one Rhino layer each."""
    f = new_file()
    for layer, rgb in zip(layers, layer_colors(layers), strict=True):
        index = add_layer(f, layer.name, rgb)
        plain = attributes(index)
        for x, y, z in layer.point_array().tolist():
            f.Objects.AddPoint(rhino3dm.Point3d(x, y, z), plain)
        for a, b in layer.line_array().tolist():
            f.Objects.AddLine(rhino3dm.Point3d(*a), rhino3dm.Point3d(*b), plain)
        for mesh in layer.meshes:
            f.Objects.AddMesh(rhino_mesh(mesh), attributes(index, mesh.name, mesh.attributes))
    if extra is not None:
        extra(f)
    save_file(f, path, version)
