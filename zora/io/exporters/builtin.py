"""The generic exporters: ``register(add)`` adds each to the registry."""

from __future__ import annotations

from collections.abc import Callable

from zora.io.exporters import (
    dxffile,
    glbfile,
    jsonfile,
    objfile,
    rhinofile,
    tablefile,
    threejsfile,
    vrmlfile,
)


def register(add: Callable[..., None]) -> None:
    """Call ``add(name, write, description, ...)`` (``register_exporter``) for each format."""
    add("csv", tablefile.write_csv, "points of every layer: layer,index,x,y,z (m)")
    add("obj", objfile.write_obj,
        "Wavefront OBJ: points as vertices, relations as lines, meshes as faces")
    add("dxf", dxffile.write_dxf,
        "AutoCAD DXF (R2010): points, 3D lines and polyface meshes, a layer per group")
    add("3dm", rhinofile.write_3dm, "Rhino 3DM: points, lines and meshes, a layer per group",
        options=(rhinofile.RHINO_OPTION,))
    add("vrml", vrmlfile.write_vrml,
        "VRML97: particles as small boxes, relations as lines, meshes as faces")
    add("json", jsonfile.write_json, "JSON: layers of points, lines and meshes")
    add("glb", glbfile.write_glb, "glTF binary: meshes and lines, for web viewers")
    add("threejs", threejsfile.write_threejs,
        "three.js JSON scene (ObjectLoader; Design Explorer's 3D view)", suffix=".json")
