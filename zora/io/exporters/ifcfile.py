"""IFC 4 for BIM (ifcopenshell): a project, site, building and storey in metres, and the
building elements an application adds to it (columns, slabs, members), each of a named
material (``IfcMaterial`` of an IFC 4 category, with a surface colour so viewers show
it; BIM checkers flag elements without one).

ifcopenshell is the optional extra ``bim`` (``pip install 'zora-toolbox[bim]'``; the
project's ``./zora.sh`` installs it). Element geometry is either a profile extruded along
the element's own z axis (columns, slabs) or a closed faceted solid (boards).
"""

from __future__ import annotations

import os
import uuid
from typing import Any

import numpy as np

from zora.io.atomic import atomic_path


def _ifcopenshell() -> Any:
    try:
        import ifcopenshell
        import ifcopenshell.api
    except ImportError:
        from zora.core.errors import SetupError

        raise SetupError("IFC export needs ifcopenshell: pip install 'zora-toolbox[bim]' "
                           "(./zora.sh installs it)") from None
    return ifcopenshell


#: the surface colour (RGB, 0..1) a material of each IFC 4 category is shown in
CATEGORY_COLOURS = {"concrete": (0.74, 0.74, 0.72), "steel": (0.55, 0.57, 0.60),
                    "wood": (0.78, 0.62, 0.42)}


def placement(origin: Any, z_axis: Any = (0, 0, 1), x_axis: Any | None = None) -> np.ndarray:
    """A 4 x 4 placement matrix (m): ``origin``, local z along ``z_axis``, local x along
    ``x_axis`` made square to z (any perpendicular if None)."""
    z = np.asarray(z_axis, float)
    z = z / np.linalg.norm(z)
    if x_axis is None:
        x_axis = (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0)
    x = np.asarray(x_axis, float)
    x = x - (x @ z) * z
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, np.cross(z, x), z, np.asarray(origin, float)
    return m


class IfcModel:
    """An IFC 4 file being built: ``storey`` holds every element added."""

    def __init__(self, project: str, building: str) -> None:
        ifc = _ifcopenshell()
        self._api = ifc.api
        run = ifc.api.run
        self.file = run("project.create_file", version="IFC4")
        self.project = run("root.create_entity", self.file, ifc_class="IfcProject",
                           name=project)
        run("unit.assign_unit", self.file, length={"is_metric": True, "raw": "METERS"},
            area={"is_metric": True, "raw": "SQUARE_METERS"},
            volume={"is_metric": True, "raw": "CUBIC_METERS"})
        model = run("context.add_context", self.file, context_type="Model")
        self.body = run("context.add_context", self.file, context_type="Model",
                        context_identifier="Body", target_view="MODEL_VIEW", parent=model)
        site = run("root.create_entity", self.file, ifc_class="IfcSite", name="site")
        self.building = run("root.create_entity", self.file, ifc_class="IfcBuilding",
                            name=building)
        self.storey = run("root.create_entity", self.file, ifc_class="IfcBuildingStorey",
                          name="ground")
        run("aggregate.assign_object", self.file, products=[site], relating_object=self.project)
        run("aggregate.assign_object", self.file, products=[self.building],
            relating_object=site)
        run("aggregate.assign_object", self.file, products=[self.storey],
            relating_object=self.building)
        for product in (site, self.building, self.storey):
            run("geometry.edit_object_placement", self.file, product=product)
        self._contained: list[Any] = []
        self._materials: dict[str, tuple[Any, list[Any]]] = {}  # name: (material, elements)

    def _element(self, ifc_class: str, name: str, tag: str | None,
                 predefined: str | None, material: str) -> Any:
        run = self._api.run
        element = run("root.create_entity", self.file, ifc_class=ifc_class, name=name,
                      predefined_type=predefined)
        # a GlobalId that follows from the name, so the same model gives the same file
        element.GlobalId = _guid(self.project.Name, ifc_class, name)
        if tag is not None:
            element.Tag = tag
        self._contained.append(element)  # put in the storey at once when written
        self._material(material)[1].append(element)
        return element

    def _material(self, category: str) -> tuple[Any, list[Any]]:
        """The material named ``category`` (one of ``CATEGORY_COLOURS``), made once with
        its surface style, and the elements of it so far."""
        if category not in self._materials:
            run = self._api.run
            material = run("material.add_material", self.file, name=category,
                           category=category)
            style = run("style.add_style", self.file, name=category)
            r, g, b = CATEGORY_COLOURS[category]
            run("style.add_surface_style", self.file, style=style,
                attributes={"SurfaceColour": {"Name": None, "Red": r, "Green": g, "Blue": b}})
            run("style.assign_material_style", self.file, material=material, style=style,
                context=self.body)
            self._materials[category] = (material, [])
        return self._materials[category]

    def extruded(self, ifc_class: str, name: str, profile: Any, depth: float,
                 matrix: np.ndarray, material: str, tag: str | None = None,
                 predefined: str | None = None) -> Any:
        """An element of ``material`` whose body is ``profile`` extruded ``depth`` metres
        along the local z of ``matrix`` (its placement)."""
        run = self._api.run
        element = self._element(ifc_class, name, tag, predefined, material)
        rep = run("geometry.add_profile_representation", self.file, context=self.body,
                  profile=profile, depth=depth, cardinal_point=None)
        run("geometry.assign_representation", self.file, product=element, representation=rep)
        run("geometry.edit_object_placement", self.file, product=element, matrix=matrix)
        return element

    def solid(self, ifc_class: str, name: str, vertices: np.ndarray,
              faces: list[tuple[int, ...]], material: str, tag: str | None = None,
              predefined: str | None = None) -> Any:
        """An element of ``material`` whose body is the closed faceted solid ``vertices``
        (V, 3) in world metres, ``faces`` counter-clockwise seen from outside."""
        run = self._api.run
        element = self._element(ifc_class, name, tag, predefined, material)
        origin = np.asarray(vertices, float).mean(axis=0)
        local = (np.asarray(vertices, float) - origin).tolist()
        rep = run("geometry.add_mesh_representation", self.file, context=self.body,
                  vertices=[local], faces=[[list(f) for f in faces]],
                  force_faceted_brep=True)
        run("geometry.assign_representation", self.file, product=element, representation=rep)
        run("geometry.edit_object_placement", self.file, product=element,
            matrix=placement(origin))
        return element

    def circle(self, radius: float, name: str = "circle") -> Any:
        """A circular area profile of ``radius`` metres."""
        return self.file.create_entity("IfcCircleProfileDef", ProfileType="AREA",
                                       ProfileName=name, Radius=float(radius))

    def polygon(self, outline: np.ndarray, holes: list[np.ndarray] = ()) -> Any:
        """An area profile bounded by a plan polygon (K, 2) in metres, with holes."""
        def curve(points: np.ndarray) -> Any:
            pts = [self.file.createIfcCartesianPoint([float(x), float(y)])
                   for x, y in np.asarray(points, float)]
            return self.file.createIfcPolyline(pts + pts[:1])

        if len(holes):
            return self.file.create_entity(
                "IfcArbitraryProfileDefWithVoids", ProfileType="AREA",
                OuterCurve=curve(outline), InnerCurves=[curve(h) for h in holes])
        return self.file.create_entity("IfcArbitraryClosedProfileDef", ProfileType="AREA",
                                       OuterCurve=curve(outline))

    def properties(self, element: Any, pset: str, values: dict[str, Any]) -> None:
        """A property set on ``element`` (numbers, text, booleans)."""
        run = self._api.run
        p = run("pset.add_pset", self.file, product=element, name=pset)
        run("pset.edit_pset", self.file, pset=p, properties=values)

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write the file atomically (IFC-SPF text)."""
        if self._contained:  # one containment relation for every element
            self._api.run("spatial.assign_container", self.file, products=self._contained,
                          relating_structure=self.storey)
            self._contained = []
        for material, elements in self._materials.values():  # one relation per material
            if elements:
                self._api.run("material.assign_material", self.file, products=elements,
                              type="IfcMaterial", material=material)
                elements.clear()
        with atomic_path(path) as tmp:
            self.file.write(str(tmp))


def _guid(*parts: str) -> str:
    _ifcopenshell()
    import ifcopenshell.guid

    return ifcopenshell.guid.compress(uuid.uuid5(uuid.NAMESPACE_URL,
                                                 "zora:" + "/".join(parts)).hex)
