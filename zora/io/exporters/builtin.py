"""Registers the generic exporters (importing this module is enough)."""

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
from zora.io.exporters.registry import register_exporter

register_exporter("csv", tablefile.write_csv, "points of every layer: layer,index,x,y,z (m)")
register_exporter("obj", objfile.write_obj,
                  "Wavefront OBJ: points as vertices, relations as lines, meshes as faces")
register_exporter("dxf", dxffile.write_dxf,
                  "AutoCAD DXF (R2010): points, 3D lines and polyface meshes, a layer per group")
register_exporter("3dm", rhinofile.write_3dm,
                  "Rhino 3DM: points, lines and meshes, a layer per group",
                  options=(rhinofile.RHINO_OPTION,))
register_exporter("vrml", vrmlfile.write_vrml,
                  "VRML97: particles as small boxes, relations as lines, meshes as faces")
register_exporter("json", jsonfile.write_json, "JSON: layers of points, lines and meshes")
register_exporter("glb", glbfile.write_glb, "glTF binary: meshes and lines, for web viewers")
register_exporter("threejs", threejsfile.write_threejs,
                  "three.js JSON scene (ObjectLoader; Design Explorer's 3D view)",
                  suffix=".json")
