"""AutoCAD DXF with ezdxf: points, 3D lines and polyface meshes, one layer per group."""

from __future__ import annotations

import os

import ezdxf

from zora.io.atomic import atomic_path
from zora.io.geometry import Layer, extract
from zora.model import Model


def write_dxf(model: Model, path: str | os.PathLike[str]) -> None:
    """Write the model's geometry as a DXF R2010 drawing in metres."""
    write_dxf_layers(extract(model), path)


def write_dxf_layers(layers: list[Layer], path: str | os.PathLike[str]) -> None:
    """Write layers of geometry as a DXF R2010 drawing in metres, one DXF layer each."""
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    msp = doc.modelspace()
    for layer in layers:
        doc.layers.add(layer.name)
        attribs = {"layer": layer.name}
        for point in layer.point_array().tolist():
            msp.add_point(point, dxfattribs=attribs)
        for a, b in layer.line_array().tolist():
            msp.add_line(a, b, dxfattribs=attribs)
        for mesh in layer.meshes:
            face = msp.add_polyface(dxfattribs=attribs)
            face.append_faces([[tuple(mesh.vertices[i]) for i in f] for f in mesh.faces])
            face.optimize()
    with atomic_path(path) as tmp:
        doc.saveas(tmp)
