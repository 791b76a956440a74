"""Where the Twister's columns can stand, and how much of the slab they can carry at most.

A habitat can be valid as a drawing and still leave no room for a column (a slab narrower
than a column with its edge clearance, paths that take the whole ground) or leave strips no
bearing circle reaches. This module answers both before a run, with the rules the swarm
keeps and ``metrics.measure`` counts:

- a top of a column of diameter ``d`` lies on the slab at least ``d / 2`` from its outline,
  every opening and every joint;
- its foot lies at least ``width / 2 + d / 2`` from every path's centreline, and at most
  ``height * tan(max_tilt)`` (the lean) from below its top;
- it carries the slab within its bearing radius, ``bearing_radius_per_diameter * d``.

Areas are in m^2, lengths in metres; the geometry is shapely's.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

if TYPE_CHECKING:  # the habitat module calls this one when it reads a habitat
    from zora.apps.twister.habitat import Habitat

#: bands of diameters between the smallest and the largest, for the carried region
DIAMETER_STEPS = 4

#: how much further off a path (m) the swarm holds a top than its foot needs at the tilt
#: limit, so that the foot has room between the lean and the path
PATH_MARGIN = 0.15

#: how far beyond ``top_path_reach`` the swarm's push of tops off a path reaches (m)
PATH_PUSH_REACH = 1.0


def lean(habitat: Habitat) -> float:
    """How far (m) a foot may stand from below its top at the tilt limit."""
    return habitat.height * math.tan(math.radians(habitat.columns["max_tilt_deg"]))


def top_path_clearance(habitat: Habitat) -> np.ndarray:
    """Per path: the swarm's hard limit on a top (m from the centreline, plus half the
    column's diameter), a ``PATH_MARGIN`` further than its foot needs at the tilt limit."""
    return np.array([max(p.width / 2 - lean(habitat) + PATH_MARGIN, 0.0)
                     for p in habitat.paths])


def top_path_reach(habitat: Habitat) -> np.ndarray:
    """Per path: where (m from the centreline, plus ``PATH_PUSH_REACH``) the swarm's push
    of a top off it begins, so that a top right above a path can lean its foot off it."""
    dmax = habitat.columns["max_diameter"]
    return np.array([max(p.width / 2 + dmax / 2 + 2 * PATH_MARGIN - lean(habitat), 0.0)
                     for p in habitat.paths])


@dataclass(frozen=True)
class Reach:
    """What a habitat allows: the plan region (m^2) where a top of the smallest column can
    stand, and the largest share of the slab any columns could carry (0..1)."""

    stand_area: float
    carried_max: float
    uncovered_at: tuple[float, float] | None = None  # in the largest unreachable piece


def slab(habitat: Habitat) -> BaseGeometry:
    """The slab as a shapely polygon: the outline without the openings."""
    return Polygon(habitat.outline, [o for o in habitat.openings]).buffer(0)


def top_region(habitat: Habitat, diameter: float,
               path_off: np.ndarray | None = None) -> BaseGeometry:
    """Where the top of a column of ``diameter`` (m) may stand under every rule: its foot
    at least ``width / 2 + diameter / 2`` off each path and within the lean. With
    ``path_off`` (m, per path), the top at least that far off each path's centreline
    instead (the swarm's limits)."""
    half = diameter / 2
    region = Polygon(habitat.outline).buffer(-half)
    for opening in habitat.openings:
        region = region.difference(Polygon(opening).buffer(half))
    if habitat.joints:
        region = region.difference(MultiLineString([j.tolist() for j in habitat.joints])
                                   .buffer(half))
    if not habitat.paths or region.is_empty:
        return region
    if path_off is not None:
        return region.difference(unary_union([
            LineString(p.centreline).buffer(float(off))
            for p, off in zip(habitat.paths, path_off, strict=True) if off > 0]))
    sway = lean(habitat)
    x0, y0, x1, y1 = region.bounds
    pad = sway + 1.0
    ground = box(x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    kept = unary_union([LineString(p.centreline).buffer(p.width / 2 + half)
                        for p in habitat.paths])
    feet = ground.difference(kept)  # where a foot may stand
    return region.intersection(feet.buffer(sway) if sway > 0 else feet)


def carriable(habitat: Habitat, path_off: np.ndarray | None = None) -> BaseGeometry:
    """The plan region some column could carry (m): within the bearing radius of the
    largest diameter of each band of diameters from where the band's smallest column may
    stand (``top_region``, with ``path_off``; an upper bound, tight as the bands are
    narrow)."""
    cols = habitat.columns
    dmin, dmax, k = (cols["min_diameter"], cols["max_diameter"],
                     cols["bearing_radius_per_diameter"])
    steps = np.linspace(dmin, dmax, DIAMETER_STEPS + 1)
    return unary_union([top_region(habitat, float(lo), path_off).buffer(k * float(hi))
                        for lo, hi in itertools.pairwise(steps)])


def swarm_carriable(habitat: Habitat) -> BaseGeometry:
    """The plan region the swarm's columns can carry without pressing into the push off a
    path (``top_path_reach``): the slab beyond is no column's load."""
    if not habitat.paths:
        return carriable(habitat)
    return carriable(habitat, top_path_reach(habitat) + PATH_PUSH_REACH)


def swarm_top_region(habitat: Habitat, diameter: float) -> BaseGeometry:
    """Where the swarm's hard limits let a top of a column of ``diameter`` (m) stand."""
    if not habitat.paths:
        return top_region(habitat, diameter)
    return top_region(habitat, diameter, top_path_clearance(habitat) + diameter / 2)


def reach(habitat: Habitat) -> Reach:
    """The region the smallest column can stand in and an upper bound on the carried share
    (``carriable``), with a point in the largest piece of slab no column can carry."""
    plate = slab(habitat)
    stand = top_region(habitat, habitat.columns["min_diameter"])
    if stand.is_empty or plate.area <= 0:
        return Reach(float(stand.area), 0.0)
    gap = plate.difference(carriable(habitat))
    at = None
    if gap.area > 0:
        largest = max(getattr(gap, "geoms", [gap]), key=lambda g: g.area)
        point = largest.representative_point()
        at = (float(point.x), float(point.y))
    return Reach(float(stand.area), float(1.0 - gap.area / plate.area), at)


def why_no_room(habitat: Habitat) -> str:
    """Which rule takes the last room for a column, for the error when none can stand."""
    dmin = habitat.columns["min_diameter"]
    outline = Polygon(habitat.outline)
    if outline.buffer(-dmin / 2).is_empty:
        return (f"the slab is nowhere wider than a column of the smallest diameter "
                f"({dmin:g} m) with its edge clearance")
    without_paths = dataclasses.replace(habitat, paths=[])
    if top_region(without_paths, dmin).is_empty:
        return ("openings and joints leave no room on the slab for a column of the smallest "
                f"diameter ({dmin:g} m)")
    return (f"the paths take the ground under the whole slab (a foot may lean "
            f"{lean(habitat):.3g} m "
            f"from below its top at the tilt limit of {habitat.columns['max_tilt_deg']:g} "
            f"degrees)")


@dataclass(frozen=True)
class RoomGrid:
    """The largest diameter (m) a column may grow to with its top in each cell of a plan
    grid: twice the most clearance (from the slab's edges, openings, joints and the
    swarm's limits on paths) within ``ROOM_REACH`` of the cell, at most the largest
    diameter. Where the slab is narrower than a column of the largest diameter with its
    clearances, a column there would break the edge rule whatever the limits did."""

    origin: tuple[float, float]
    spacing: float
    diameters: np.ndarray  # (rows along y, columns along x)

    def at(self, points: np.ndarray) -> np.ndarray:
        """The largest diameter (m) for tops at plan ``points`` (N, 2)."""
        ny, nx = self.diameters.shape
        i = np.clip(np.floor((points[:, 0] - self.origin[0]) / self.spacing), 0, nx - 1)
        j = np.clip(np.floor((points[:, 1] - self.origin[1]) / self.spacing), 0, ny - 1)
        return self.diameters[j.astype(np.int64), i.astype(np.int64)]


#: how far (m) from its place a column is counted on to find the room to grow into
ROOM_REACH = 0.6

#: the room grid's spacing (m): a cap errs by at most two of it, on the small side
ROOM_SPACING = 0.1


def room_grid(habitat: Habitat, spacing: float = ROOM_SPACING) -> RoomGrid | None:
    """The ``RoomGrid`` of a habitat under the swarm's limits, or None where every place
    a top of the smallest column may stand lies within ``ROOM_REACH`` of one where a
    column of the largest may (the room caps nothing). The clearance is the Euclidean
    distance transform of the grid cells where a top may stand (scipy)."""
    from scipy.ndimage import distance_transform_edt, maximum_filter

    cols = habitat.columns
    dmin, dmax = cols["min_diameter"], cols["max_diameter"]
    smallest = swarm_top_region(habitat, dmin)
    if smallest.difference(swarm_top_region(habitat, dmax).buffer(ROOM_REACH)).area <= 0:
        return None
    x0, y0, x1, y1 = (float(v) for v in Polygon(habitat.outline).bounds)
    x0, y0 = x0 - spacing, y0 - spacing  # a border of cells off the slab all round
    xs = np.arange(x0, x1 + 2 * spacing, spacing) + spacing / 2
    ys = np.arange(y0, y1 + 2 * spacing, spacing) + spacing / 2
    gx, gy = np.meshgrid(xs, ys)
    free = slab(habitat)  # where a top's centre may be, but for its own half diameter
    if habitat.joints:
        free = free.difference(MultiLineString([j.tolist() for j in habitat.joints])
                               .buffer(spacing / 2))
    if habitat.paths:
        free = free.difference(unary_union([
            LineString(p.centreline).buffer(float(off))
            for p, off in zip(habitat.paths, top_path_clearance(habitat), strict=True)
            if off > 0]))
    inside = shapely.contains_xy(free, gx, gy)
    # from a cell's centre to the nearest centre off the limits, less a cell: the limit
    # lies at least that far (the cap errs by at most two cells, on the small side)
    clear = distance_transform_edt(inside, sampling=spacing) - spacing
    k = math.ceil(ROOM_REACH / spacing)
    ii, jj = np.mgrid[-k:k + 1, -k:k + 1]
    most = maximum_filter(np.where(inside, clear, 0.0),
                          footprint=(ii**2 + jj**2) * spacing**2 <= ROOM_REACH**2,
                          mode="constant", cval=0.0)
    return RoomGrid((x0, y0), spacing, np.minimum(2 * most, dmax))
