"""Rhino 3DM with rhino3dm: points, lines and meshes, one layer per group."""

from __future__ import annotations

import os

import rhino3dm

from zora.io.atomic import atomic_path
from zora.io.geometry import Layer, extract
from zora.model import Model


def write_3dm(model: Model, path: str | os.PathLike[str]) -> None:
    """Write the model's geometry as a Rhino 8 file in metres."""
    write_3dm_layers(extract(model), path)


def write_3dm_layers(layers: list[Layer], path: str | os.PathLike[str]) -> None:
    """Write layers of geometry as a Rhino 8 file in metres, one Rhino layer each."""
    f = rhino3dm.File3dm()
    f.Settings.ModelUnitSystem = rhino3dm.UnitSystem.Meters
    for layer in layers:
        rl = rhino3dm.Layer()
        rl.Name = layer.name
        index = f.Layers.Add(rl)
        attrs = rhino3dm.ObjectAttributes()
        attrs.LayerIndex = index
        for x, y, z in layer.point_array().tolist():
            f.Objects.AddPoint(rhino3dm.Point3d(x, y, z), attrs)
        for a, b in layer.line_array().tolist():
            f.Objects.AddLine(rhino3dm.Point3d(*a), rhino3dm.Point3d(*b), attrs)
        for mesh in layer.meshes:
            rm = rhino3dm.Mesh()
            for x, y, z in mesh.vertices.tolist():
                rm.Vertices.Add(x, y, z)
            for face in mesh.faces:
                if len(face) == 4:
                    rm.Faces.AddFace(*face)
                elif len(face) == 3:
                    rm.Faces.AddFace(face[0], face[1], face[2])
                else:  # fan an n-gon into triangles
                    for k in range(1, len(face) - 1):
                        rm.Faces.AddFace(face[0], face[k], face[k + 1])
            rm.Normals.ComputeNormals()
            f.Objects.AddMesh(rm, attrs)
    with atomic_path(path) as tmp:
        if not f.Write(str(tmp), 8):
            raise OSError(f"{path}: rhino3dm could not write the file")
