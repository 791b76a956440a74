"""AutoCAD DXF with ezdxf: points, 3D lines and polyface meshes, one layer per group.

Drawings are R2010 in metres (``$INSUNITS`` 6, metric), each layer in its own colour,
with ``$EXTMIN``/``$EXTMAX`` set so "zoom extents" frames the model. A named mesh (a
board) is a block of that name, inserted once with an ``ID`` attribute, so AutoCAD lists
it by the id the cut list uses.
"""

from __future__ import annotations

import os
import re

import ezdxf
from ezdxf import colors

from zora.io.atomic import atomic_path
from zora.io.geometry import Layer, extract, layer_colors
from zora.model import Model


def write_dxf(model: Model, path: str | os.PathLike[str]) -> None:
    """Write the model's geometry as a DXF R2010 drawing in metres."""
    write_dxf_layers(extract(model), path)


def new_drawing() -> ezdxf.document.Drawing:
    """An empty R2010 drawing in metres."""
    doc = ezdxf.new("R2010", setup=True)
    doc.units = ezdxf.units.M
    doc.header["$MEASUREMENT"] = 1  # metric
    doc.header["$LUNITS"] = 2  # decimal
    return doc


def add_layer(doc: ezdxf.document.Drawing, name: str, rgb: tuple[int, int, int]) -> None:
    """A layer in a true colour, with the nearest standard colour for old readers."""
    layer = doc.layers.add(name)
    layer.color = _nearest_aci(rgb)
    layer.rgb = rgb


def _nearest_aci(rgb: tuple[int, int, int]) -> int:
    best, dist = 7, None
    for aci in range(1, 256):
        r, g, b = colors.aci2rgb(aci)
        d = (r - rgb[0]) ** 2 + (g - rgb[1]) ** 2 + (b - rgb[2]) ** 2
        if dist is None or d < dist:
            best, dist = aci, d
    return best


def save_drawing(doc: ezdxf.document.Drawing, path: str | os.PathLike[str]) -> None:
    """Set the extents from what is drawn, then write the drawing atomically."""
    from ezdxf import bbox

    msp = doc.modelspace()
    box = bbox.extents(msp, fast=True)
    if box.has_data:  # the header's $EXTMIN/$EXTMAX are written from the layout's own
        msp.dxf.extmin, msp.dxf.extmax = tuple(box.extmin), tuple(box.extmax)
        doc.header["$EXTMIN"], doc.header["$EXTMAX"] = tuple(box.extmin), tuple(box.extmax)
        size = box.size
        doc.set_modelspace_vport(height=max(size.x, size.y, 1e-6) * 1.1,
                                 center=(box.center.x, box.center.y))
    with atomic_path(path) as tmp:
        doc.saveas(tmp)


def block_name(name: str) -> str:
    """A name DXF accepts for a block: no <>/\\":;?*|=` characters."""
    return re.sub(r'[<>/\\":;?*|=`]', "_", name)


def write_dxf_layers(layers: list[Layer], path: str | os.PathLike[str]) -> None:
    """Write layers of geometry as a DXF R2010 drawing in metres, one DXF layer each."""
    doc = new_drawing()
    msp = doc.modelspace()
    for layer, rgb in zip(layers, layer_colors(layers), strict=True):
        add_layer(doc, layer.name, rgb)
        attribs = {"layer": layer.name}
        for point in layer.point_array().tolist():
            msp.add_point(point, dxfattribs=attribs)
        for a, b in layer.line_array().tolist():
            msp.add_line(a, b, dxfattribs=attribs)
        for mesh in layer.meshes:
            polygons = [[tuple(mesh.vertices[i]) for i in f] for f in mesh.faces]
            if not mesh.name:
                face = msp.add_polyface(dxfattribs=attribs)
                face.append_faces(polygons)
                face.optimize()
                continue
            name = block_name(mesh.name)
            block = doc.blocks.new(name=name)
            face = block.add_polyface(dxfattribs={"layer": "0"})
            face.append_faces(polygons)
            face.optimize()
            block.add_attdef("ID", (0, 0, 0), dxfattribs={"layer": "0", "height": 0.01,
                                                         "flags": 1})  # invisible
            ref = msp.add_blockref(name, (0, 0, 0), dxfattribs=attribs)
            ref.add_auto_attribs({"ID": mesh.name})
    save_drawing(doc, path)
