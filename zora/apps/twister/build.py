"""Building the Twister model from a habitat, with the toolbox's own components."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import zora
from zora.apps.twister import habitat as habitats
from zora.apps.twister import reach
from zora.apps.twister.metrics import COVERING_DENSITY
from zora.apps.twister.pull import CellPull
from zora.apps.twister.swarm import ColumnSwarm
from zora.physics.repellers import LineRepeller, PairRepeller


class Habitat(zora.Component, type_name="twister.Habitat"):
    """The habitat the swarm lives in, kept in the model (and its files) as JSON."""

    renderer = "zora.apps.twister.view:HabitatRenderer"  # how zora view draws it

    spec = zora.Property("str", "{}", doc="the habitat in the JSON habitat format")

    def __init__(self, spec: str = "{}", name: str | None = None,
                 plan: habitats.Habitat | None = None, **props: Any) -> None:
        """``plan``: the habitat ``spec`` was written from, if at hand (not parsed and
        checked again)."""
        self._plan: tuple[str, habitats.Habitat] | None = None
        self._notes: list[str] = []
        super().__init__(name or "habitat", spec=spec, **props)
        if plan is not None:
            self._plan = (spec, plan)

    def notes(self) -> list[str]:
        """Advice from reading the habitat file (units assumed, ...)."""
        return list(self._notes)

    def add_notes(self, notes: list[str]) -> None:
        """Keep advice from reading the habitat file, for ``notes()`` (not saved)."""
        self._notes.extend(notes)

    def plan(self) -> habitats.Habitat:
        """The habitat, parsed from ``spec`` (once per value of ``spec``)."""
        import json

        spec = self._values["spec"]
        if self._plan is None or self._plan[0] != spec:
            self._plan = (spec, habitats.from_dict(json.loads(spec)))
        return self._plan[1]


def _flatten(lines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    starts = np.cumsum([0] + [len(line) for line in lines[:-1]]) if lines else np.zeros(0)
    points = np.concatenate(lines) if lines else np.zeros((0, 2))
    return points, np.asarray(starts, dtype=np.int64)


def twister(habitat: str = "", path_width: float = 3.0, seed: int = 0, dt: float = 0.05,
            start_fraction: float = 0.5, push: float = 10.0, drag: float = 4.0) -> zora.Model:
    """The Groningen Twister: a swarm of columns settling under a slab.

    Args:
        habitat: a habitat file (JSON, or DXF with layers SLAB, OPENING, JOINT, PATH);
            empty for the built-in Stadsbalkon plan.
        path_width: width (m) of paths read from a DXF.
        seed: seed of the random generator (start positions, splits).
        dt: time step (s).
        start_fraction: columns at the start, as a share of the covering bound (0..2).
        push: stiffness (N/m) of every repeller.
        drag: viscous drag (N s/m) on tops and feet.
    """
    if not 0 < start_fraction <= 2:
        raise ValueError(f"start_fraction {start_fraction:g}: must lie in 0..2 (a share of "
                         f"the covering bound, above 0)")
    if not 0 < path_width <= 100:
        raise ValueError(f"path_width {path_width:g} m: must lie in 0..100 m, above 0")
    plan = habitats.read(habitat, path_width) if habitat else habitats.stadsbalkon()
    cols = plan.columns
    model = zora.Model("twister", dt=dt, seed=seed, tolerance=1e-4)
    model.add(Habitat(plan.to_json(), plan=plan)).add_notes(plan.notes)
    swarm = model.add(ColumnSwarm(min_diameter=cols["min_diameter"],
                                  max_diameter=cols["max_diameter"],
                                  bearing_radius_per_diameter=cols["bearing_radius_per_diameter"],
                                  max_tilt_deg=cols["max_tilt_deg"], height=plan.height))
    tops = swarm.add(zora.Group("tops"))
    feet = swarm.add(zora.Group("feet"))
    swarm.add(zora.Group("columns"))
    margin = reach.PATH_MARGIN
    # neighbouring bearing circles overlap so that three of them leave no gap: centres
    # sqrt(3) radii apart in a hexagonal arrangement
    model.add(PairRepeller(tops, stiffness=push, scale=math.sqrt(3) / 2, name="tops-apart"))
    model.add(PairRepeller(feet, stiffness=push, scale=1.0, reach=2 * margin,
                           name="feet-apart"))
    # The pushes are soft, so every rule is also a hard limit (``clearance``): a top's
    # radius is its bearing radius, so a column's own half diameter is this share of it
    half_d = 0.5 / cols["bearing_radius_per_diameter"]
    edge = {"stiffness": push, "reach": 0.0, "radius_factor": 0.5, "clearance_factor": half_d}
    outline, starts = _flatten([plan.outline])
    model.add(LineRepeller(tops, outline, starts, closed=True, side="inside", name="slab-edge",
                           clearance=np.zeros(len(starts)), **edge))
    if plan.openings:
        pts, st = _flatten(plan.openings)
        model.add(LineRepeller(tops, pts, st, closed=True, side="outside", name="openings",
                               clearance=np.zeros(len(st)), **edge))
    if plan.joints:
        pts, st = _flatten(plan.joints)
        model.add(LineRepeller(tops, pts, st, name="joints", clearance=np.zeros(len(st)),
                               **edge))
    if plan.paths:
        pts, st = _flatten([p.centreline for p in plan.paths])
        half = np.array([p.width / 2 for p in plan.paths])
        model.add(LineRepeller(feet, pts, st, line_reach=half, reach=margin, radius_factor=1.0,
                               stiffness=push, clearance=half, clearance_factor=1.0,
                               name="paths"))
        # a top right above a path could not lean its foot far enough off it (held a
        # margin further off, so that its foot has room between the tilt and the path)
        model.add(LineRepeller(tops, pts, st, line_reach=reach.top_path_reach(plan),
                               reach=reach.PATH_PUSH_REACH, stiffness=push,
                               clearance=reach.top_path_clearance(plan),
                               clearance_factor=half_d, name="paths-under"))
    model.add(CellPull(swarm))
    model.add(zora.ViscousDrag(tops, coefficient=drag, name="tops-drag"))
    model.add(zora.ViscousDrag(feet, coefficient=drag, name="feet-drag"))
    r_max = cols["bearing_radius_per_diameter"] * cols["max_diameter"]
    count = max(1, round(start_fraction * COVERING_DENSITY * plan.area() / (math.pi * r_max**2)))
    x0, y0, x1, y1 = plan.bounds()
    placed = 0
    while placed < count:
        xy = model.rng.uniform((x0, y0), (x1, y1))
        if plan.on_slab(xy[None])[0]:
            swarm.add_column(xy, cols["min_diameter"])
            placed += 1
    return model
