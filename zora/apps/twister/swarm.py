"""The column agents and the swarm that runs their rules.

A column is a top particle under the slab and a foot particle on the ground, kept one
above the other by an axis spring that allows a limited tilt. Its bearing circle (radius
``bearing_radius_per_diameter * diameter``) is the part of the slab it carries; the tops'
``radius`` is that bearing radius, so the repellers keep neighbouring circles just
overlapping, and the feet's ``radius`` is half the diameter.

Each step the swarm reads the pressure on every top (the sum of the pushes from
neighbours, slab edges, joints and openings). Every ``sense_every`` seconds it also
measures each column's load on the part of the slab nearer to its top than to any other
(its cell, sampled on a grid): the ``uncovered`` area no bearing circle carries, and the
``sole_load``, the area only this column carries. A column *copes* when its uncovered
area is within ``tolerance``; it is *over-supported* when its sole load is within
``tolerance`` too (its neighbours would carry its cell without it). For every column not
held in place:

* pressure below ``grow_below``, or not coping: it grows; pressure above
  ``shrink_above`` while coping: it shrinks;
* at the maximum diameter and still not coping for twice ``patience`` seconds: it splits
  into two columns of the smallest size, one where it stood and one towards the part of
  its cell that nobody carries;
* at the minimum diameter and still over-supported (or pushed harder than ``die_above``)
  for ``patience`` seconds: it dies and leaves the habitat; of two neighbours that could
  both go, only one goes at a time.

A column with some of its cell bare, but no more than the tolerance, keeps its size: it
neither grows nor shrinks, so it does not dither at the edge of coping. Every top is also
drawn towards the middle of its cell by a force (``cell_pull``, applied by ``CellPull``):
the cells even out, as in Lloyd's relaxation, so no column carries a long cell while its
neighbour carries a short one.

Those rules alone leave more columns than the slab needs: a crowded forest squeezes every
column to a middle size, and none reaches the smallest size at which it would die (163
columns, 1.37 times the covering bound, on the built-in plan). So once the forest is calm
and every column copes (``thin_out``), it thins out: every ``patience`` seconds the
columns whose cell their neighbours could carry, were they grown to the largest size
and moved in by what they have to spare (its ``loss`` at most ``thin_loss``), are
removed, least loss first and one per neighbourhood, while at least ``thin_carried`` of
the slab is carried. The neighbours, short of cover, grow and move into the gap. Once the
thinning has begun, a slab carried less than ``thin_carried`` makes every column with any
of its cell bare grow (the tolerance no longer excuses it), none shrinks, and a column
that cannot grow further moves towards its bare slab. A round removes no more columns
than the slab above ``thin_carried`` could lose, were no loss closed. Near a column that
had to split since the thinning began the forest is as thin as it can be, and nothing
there is removed; when no column could go and the forest is calm, the thinning is done.
The pull goes on: the forest comes to rest where it and the pushes balance.

A forest thinned too far can come to rest short of cover, its last holes each beside a
column at the largest size: no move closes one without opening another. It is then
**mended**: the column with the most bare slab of those splits, one at a time, until the
slab is carried (up to ``mend_share`` of the columns in all, and at least
``MENDS_AT_LEAST``). Once no mend is left, no
top moves towards bare slab any more (such moves only open other holes, and the forest
would never come to rest); one that cannot be mended goes back to ``carried_forest``, as
it stood before the thinning last took columns out of a forest that carried the slab,
and the thinning is done.

With ``thin_trials`` (3 by default; 0 turns them off) the thinned forest then tries to
do with fewer: at rest (calm, kinetic energy under the model's tolerance, no column still
changing size or waiting to split) and carrying the slab, it saves itself in
``checkpoint`` and takes the column of least loss out. If it comes to rest again
carrying the slab with fewer columns, the column stays gone (and the checkpoint stays
to go back to, should the forest drift short of cover or want to split later);
otherwise every column is put back as the checkpoint holds it, that column marked
``tried``: once it comes to rest short of cover, after three calm times, or as soon as a
column would have split without the checkpoint. The trials end after ``thin_trials``
failures in all (a success does not wipe them out: a success and a failure in turn, the
forest put back splitting a column each time, went on for ever).

The pushes are soft, so the rules are also hard limits (``LineRepeller`` clearances, held
after every step): a top stays half its diameter inside the slab edge, off openings and
joints, a foot off a path by half its diameter, and a top far enough from a path that its
foot can clear it within the tilt limit. A foot the tilt limit moves back onto a path is
put clear again, and its top moves over it instead.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import shapely
import shapely.ops

import zora
from zora.apps.twister import reach
from zora.apps.twister.cells import cell_sums
from zora.apps.twister.habitat import CARRIED_AIM
from zora.physics.alignment import AxisSpring

NEAR_LIMIT = 0.002  # share of the slab above thin_carried within which a thinning with
# no column left to remove is done even if not calm (the last bare bits keep it restless)
SENSING_MARGIN = 0.0005  # the columns sense the slab on a coarser grid than the metrics
# (0.35 m, not 0.25 m), which reads up to this much higher: a thinned forest is mended
# until it carries thin_carried plus this
MENDS_AT_LEAST = 3  # mends a forest of any size may make (10 % of 9 columns is none: one
# such forest came to rest at 98.2 % carried on a 20 x 10 m slab, one split short)
_NO_PULL = (np.zeros(0, np.int64), np.zeros((0, 2)), 0.0)  # no top is pulled
#: the columns of ``ColumnSwarm.checkpoint``: a column's uid, its top's and foot's
#: position and velocity, then its properties
CHECKPOINT_PROPS = ("diameter", "waiting", "uncovered", "sole_load", "born", "loss", "tried")
CHECKPOINT = ("uid", "top_x", "top_y", "top_z", "top_vx", "top_vy", "top_vz",
              "foot_x", "foot_y", "foot_z", "foot_vx", "foot_vy", "foot_vz",
              *CHECKPOINT_PROPS, "hole_x", "hole_y", "cell_x", "cell_y")


def _no_forest() -> np.ndarray:
    """A forest of no columns, in ``CHECKPOINT`` rows."""
    return np.zeros((0, len(CHECKPOINT)))


def _forest_property(doc: str) -> zora.Property:
    """A saved forest, a row of ``CHECKPOINT`` per column (or empty), the swarm's own."""
    return zora.Property("array", _no_forest(), dtype="float64",
                         shape=(None, len(CHECKPOINT)), doc=doc)


class Column(zora.Group, type_name="twister.Column"):
    """One column agent: references to its top and foot, its diameter, whether it is held."""

    top = zora.Property("ref", None, ref_type=zora.Particle, doc="the particle under the slab")
    foot = zora.Property("ref", None, ref_type=zora.Particle, doc="the particle on the ground")
    diameter = zora.Property("float", 0.25, unit="m", min=0.01, max=10.0,
                             doc="column diameter")
    fixed = zora.Property("bool", False, doc="held in place by the user: it neither moves, "
                                             "grows, splits nor dies")
    waiting = zora.Property("float", 0.0, unit="s", min=0.0, readonly=True,
                            doc="how long the split or die condition has held")
    uncovered = zora.Property("float", 0.0, unit="m^2", min=0.0, readonly=True,
                              doc="slab nearest to this column that no circle carries")
    sole_load = zora.Property("float", 1e9, unit="m^2", min=0.0, readonly=True,
                              doc="slab nearest to this column that only it carries")
    hole = zora.Property("vec3", (0.0, 0.0, 0.0), unit="m", readonly=True,
                         doc="centre of the uncovered part of its cell (plan x, y)")
    cell_centre = zora.Property("vec3", (0.0, 0.0, 0.0), unit="m", readonly=True,
                                doc="centre of its cell, the slab nearer to its top than to "
                                    "any other (plan x, y), where the top moves to")
    born = zora.Property("float", 0.0, unit="s", readonly=True,
                         doc="simulated time the column appeared (at the start or a split)")
    loss = zora.Property("float", 1e9, unit="m^2", min=0.0, readonly=True,
                         doc="slab nearest to this column that its neighbours could not "
                             "carry without it, even grown to the largest size")
    tried = zora.Property("bool", False, readonly=True,
                          doc="taken out on trial once the thinning was done, and put "
                              "back: the slab was not carried without it")
    sole_reach = zora.Property("float", 0.0, unit="m", min=0.0, readonly=True,
                               doc="how far from its top the farthest slab lies that only "
                                   "its circle carries, at the last measurement: it "
                                   "shrinks no smaller than its circle reaches there")

    def __init__(self, top: zora.Particle | None = None, foot: zora.Particle | None = None,
                 diameter: float = 0.25, fixed: bool = False, name: str | None = None,
                 **props: Any) -> None:
        super().__init__(name or "column", top=top, foot=foot, diameter=diameter, fixed=fixed,
                         **props)

    def _prop_set(self, prop: zora.Property, value: Any) -> None:
        super()._prop_set(prop, value)
        if prop.name == "fixed":
            for key in ("top", "foot"):
                body = self._values.get(key)
                if body is not None and not body.removed and body.model is not None:
                    body.fixed = value

    def tilt_deg(self) -> float:
        """Angle (degrees) of the column axis from the vertical."""
        d = np.asarray(self._values["top"].position) - np.asarray(self._values["foot"].position)
        return math.degrees(math.atan2(math.hypot(d[0], d[1]), abs(d[2])))


class ColumnSwarm(zora.Group, type_name="twister.Swarm"):
    """The population of columns and the rules they live by (see the module docstring)."""

    renderer = "zora.apps.twister.view:SwarmRenderer"  # how zora view draws it

    def _check(self, name: str, value: Any) -> None:
        v = {**self._values, name: value}
        for low, high, unit in (("min_diameter", "max_diameter", " m"),
                                ("grow_below", "shrink_above", " N"),
                                ("shrink_above", "die_above", " N")):
            if name in (low, high) and v[low] > v[high]:
                raise ValueError(f"{self.label}: {low} ({v[low]:g}{unit}) must not exceed "
                                 f"{high} ({v[high]:g}{unit})")

    min_diameter = zora.Property("float", 0.25, unit="m", min=0.05, max=5.0,
                                 doc="smallest column")
    max_diameter = zora.Property("float", 0.6, unit="m", min=0.05, max=5.0,
                                 doc="largest column")
    bearing_radius_per_diameter = zora.Property(
        "float", 6.0, min=0.5, max=100.0, doc="bearing circle radius per metre of diameter")
    max_tilt_deg = zora.Property("float", 10.0, unit="deg", min=0.0, max=45.0,
                                 doc="largest tilt of a column from the vertical")
    grow_below = zora.Property("float", 18.0, unit="N", min=0.0,
                               doc="a column grows while the pressure on its top is lower")
    shrink_above = zora.Property("float", 22.0, unit="N", min=0.0,
                                 doc="a column shrinks while the pressure is higher")
    die_above = zora.Property("float", 40.0, unit="N", min=0.0,
                              doc="at the smallest size, a column dies above this")
    grow_rate = zora.Property("float", 0.05, unit="m/s", min=0.0, max=10.0,
                              doc="diameter change per second when growing")
    shrink_rate = zora.Property("float", 0.05, unit="m/s", min=0.0, max=10.0,
                                doc="diameter change per second when shrinking")
    patience = zora.Property("float", 3.0, unit="s", min=0.0, max=1000.0,
                             doc="how long a split or die condition must hold")
    calm_time = zora.Property("float", 10.0, unit="s", min=0.0, max=10000.0,
                              doc="settled once no column split or died for this long")
    restless_share = zora.Property("float", 0.02, min=0.0, max=1.0,
                                   doc="settled while at most this share of the columns "
                                       "still change size (one dithering at a threshold "
                                       "changes nothing)")
    last_event = zora.Property("float", 0.0, unit="s", min=0.0, readonly=True,
                               doc="simulated time of the last split or death")
    height = zora.Property("float", 5.0, unit="m", min=0.1, max=100.0,
                           doc="underside of the slab above the ground")
    sense_every = zora.Property("float", 1.0, unit="s", min=0.0, max=1000.0,
                                doc="how often columns measure the slab they must carry")
    tolerance = zora.Property("float", 2.0, unit="m^2", min=0.0,
                              doc="slab area below which a column's uncovered part or sole "
                                  "load counts as none")
    sample_spacing = zora.Property("float", 0.35, unit="m", min=0.05, max=10.0,
                                   doc="grid spacing of the load measurement")
    last_sense = zora.Property("float", -1e9, unit="s", readonly=True,
                               doc="simulated time of the last load measurement")
    cells_sensed = zora.Property("float", -1e9, unit="s", readonly=True,
                                 doc="simulated time the columns' cell centres were last "
                                     "measured (a state saved before they were is not "
                                     "pulled anywhere until they are)")
    thin_out = zora.Property("bool", True,
                             doc="once the forest is calm, remove the columns whose "
                                 "neighbours could carry their slab at the largest size")
    thin_reach = zora.Property("float", 1.0, min=0.5, max=1.0,
                               doc="share of the largest bearing radius a neighbour is "
                                   "counted on to reach when judging a removal")
    thinning = zora.Property("choice", "waiting", choices=("waiting", "on", "done"),
                             readonly=True,
                             doc="the thinning out: waiting for the first calm in which "
                                 "every column copes, on, or done (calm, and no column "
                                 "left that could go)")
    thin_started = zora.Property("float", -1.0, unit="s", readonly=True,
                                 doc="when the thinning out began (-1: not yet)")
    carried = zora.Property("float", 0.0, min=0.0, max=1.0, readonly=True,
                            doc="share of the slab samples some bearing circle carries, at "
                                "the last measurement")
    thin_carried = zora.Property("float", CARRIED_AIM, min=0.0, max=1.0,
                                 doc="columns are removed only while at least this share of "
                                     "the slab is carried")
    thin_loss = zora.Property("float", 9.0, unit="m^2", min=0.0,
                              doc="a column may be removed if its neighbours, grown to the "
                                  "largest size and moved in by what they spare, would "
                                  "leave at most this much of its slab uncarried")
    thin_slack = zora.Property("float", 0.5, min=0.0, max=1.0,
                               doc="when judging a removal, a neighbour reaches further by "
                                   "what it spares (the largest bearing radius less the "
                                   "farthest slab only it carries), up to this share of "
                                   "the largest radius")
    mend_share = zora.Property("float", 0.1, min=0.0, max=1.0,
                               doc="once thinned, a calm forest still short of cover splits "
                                   "its most bare column at the largest size, up to this "
                                   "share of its columns in all, and at least three times "
                                   "(a guard against a runaway; 5 % left a forest of 66 "
                                   "columns at 98.8 %)")
    mends = zora.Property("int", 0, min=0, readonly=True,
                          doc="columns split so far to mend a forest thinned too far")
    thin_trials = zora.Property("int", 3, min=0, max=1000,
                                doc="once the thinning is done and the forest carries "
                                    "the slab at rest, take out the column of least loss "
                                    "on trial: it stays gone if the forest comes to rest "
                                    "carrying the slab with fewer columns, else the forest "
                                    "is put back as it stood; the trials end after this "
                                    "many failures in all (0: none; 3 took 1-4 columns "
                                    "off 11 of 14 plans, in 1.4-3 times the simulated "
                                    "time)")
    trials_failed = zora.Property("int", 0, min=0, readonly=True,
                                  doc="trials failed so far")
    trial_started = zora.Property("float", -1.0, unit="s", readonly=True,
                                  doc="when the trial under way began (-1: none)")
    checkpoint = _forest_property("the swarm's own: the forest as it stood before the "
                                  "last trial (a row per column: uid, top and foot "
                                  "position and velocity, diameter and sensed state), or "
                                  "empty; saved so a trial resumes exactly")
    carried_forest = _forest_property("the swarm's own: the forest (rows as in checkpoint) "
                                      "as it stood before the thinning last took columns "
                                      "out while it carried the slab, to go back to if it "
                                      "cannot be mended; emptied once used")
    cell_pull = zora.Property("float", 4.0, unit="1/s^2", min=0.0, max=100.0,
                              doc="a top is drawn towards the centre of its cell with this "
                                  "acceleration per metre of offset (CellPull): the cells "
                                  "even out")

    def __init__(self, name: str | None = None, **props: Any) -> None:
        super().__init__(name or "swarm", **props)
        self._cache: tuple[int, list[Column], np.ndarray, np.ndarray] | None = None
        # what the swarm derives from the habitat and its own limits, per name: the key it
        # was derived for and the value (``_derived``)
        self._derived: dict[str, tuple[tuple, Any]] = {}  # key: (plan, its limits...)
        self._resized = 0
        self._goals: tuple | None = None

    # -- structure ----------------------------------------------------------------------------

    @property
    def tops(self) -> zora.Group:
        return self.find("tops")

    @property
    def feet(self) -> zora.Group:
        return self.find("feet")

    @property
    def columns(self) -> zora.Group:
        return self.find("columns")

    def column_list(self) -> tuple[list[Column], np.ndarray, np.ndarray]:
        """The columns and the body rows of their tops and feet (cached per structure)."""
        world = self.model.world
        key = self._version
        if self._cache is None or self._cache[0] != key:
            cols = [c for c in self.columns.members if isinstance(c, Column) and not c.removed]
            top_ids = np.array([c._values["top"].id for c in cols], dtype=np.int64)
            foot_ids = np.array([c._values["foot"].id for c in cols], dtype=np.int64)
            self._cache = (key, cols, top_ids, foot_ids)
        _, cols, top_ids, foot_ids = self._cache
        return cols, world.bodies.rows(top_ids), world.bodies.rows(foot_ids)

    def add_column(self, xy: Any, diameter: float, foot_xy: Any = None) -> Column:
        """A new column with its top at plan point ``xy`` (m), standing vertically."""
        x, y = (float(v) for v in xy)
        fx, fy = (float(v) for v in (foot_xy if foot_xy is not None else xy))
        h = self._values["height"]
        ratio = self._values["bearing_radius_per_diameter"]
        top = self.tops.add(zora.Particle(position=(x, y, h), radius=ratio * diameter,
                                          name="top"))
        foot = self.feet.add(zora.Particle(position=(fx, fy, 0.0), radius=diameter / 2,
                                           name="foot"))
        column = self.columns.add(Column(top, foot, diameter=diameter,
                                         cell_centre=(x, y, 0.0)))
        if self.model is not None and self.model.time:
            column.set_property("born", self.model.time)
        column.add(AxisSpring(top, foot, stiffness=2.0, max_angle_deg=self.max_tilt_deg,
                              limit_stiffness=50.0, axis=(0, 0, -1), name="axis"))
        return column

    def remove_column(self, column: Column) -> None:
        """Take a column out of the habitat (its top, foot and axis go with it)."""
        self.tops.remove(column.top)
        self.feet.remove(column.foot)
        self.columns.remove(column)

    # -- rules --------------------------------------------------------------------------------

    def update(self, dt: float) -> None:
        model = self.model
        cols, top_rows, foot_rows = self.column_list()
        if not cols:
            return
        v = self._values
        bodies = model.world.bodies
        pressure = bodies.col("pressure")[top_rows]
        d = np.array([c._values["diameter"] for c in cols])
        held = np.array([c._values["fixed"] for c in cols])
        if model.time - v["last_sense"] >= v["sense_every"] - 1e-9:
            self._sense(cols, bodies.col("pos")[top_rows, :2], d)
        uncovered = np.array([c._values["uncovered"] for c in cols])
        lacking = uncovered > v["tolerance"]
        spare = np.array([c._values["sole_load"] for c in cols]) <= v["tolerance"]
        dmin, dmax = v["min_diameter"], v["max_diameter"]
        bare = lacking
        short = self._short()
        if short:  # the slab is short of cover: no column may leave any bare, none shrinks
            bare = uncovered > 0.0
        grow = (bare | (pressure < v["grow_below"])) & (d < dmax) & ~held
        # a column shrinks only while its cell is wholly carried: one with a little of it
        # bare (up to the tolerance) keeps its size, so it does not dither at the edge
        # nor while its circle reaches no further than the slab only it carries: it would
        # shrink until the next measurement (a second) and leave that slab bare, and at the
        # carried limit a forest then shrank and grew by turns for ever
        ratio = v["bearing_radius_per_diameter"]
        keep = np.array([c._values["sole_reach"] for c in cols]) / ratio
        shrink = ((pressure > v["shrink_above"]) & (uncovered <= 0.0) & (d > dmin) & ~held
                  & (not short) & (d > keep))
        room = self._room(bodies.col("pos")[top_rows, :2], dmin, dmax)
        if room is not None:  # where the slab is narrow: no larger than fits, shrink if so
            tight = (d > room + 1e-9) & ~held
            grow &= d < room
            shrink |= tight
        d_new = np.clip(d + dt * (v["grow_rate"] * grow - v["shrink_rate"] * shrink), dmin, dmax)
        d_new = np.where(shrink & ~grow, np.maximum(d_new, np.minimum(keep, d)), d_new)
        if room is not None:
            d_new = np.where(grow, np.minimum(d_new, room),
                             np.where(tight, np.maximum(d_new, room), d_new))
        d_new = np.where(held | (grow == shrink), d, d_new)
        changed = np.flatnonzero(d_new != d)
        for k in changed.tolist():
            cols[k].set_property("diameter", float(d_new[k]))
        self._resized = len(changed)
        self._size_bodies(top_rows, foot_rows, d_new)
        if len(changed):
            model.world.hold_limits()  # the clearances grew with the diameters
        self._limit_tilt(top_rows, foot_rows, held)
        # during a trial and after it succeeded, a column that cannot cover its cell is
        # the trial's answer (the forest goes back to the checkpoint)
        largest = dmax if room is None else room  # where narrow: as large as it fits
        wants_split = (d_new >= largest) & lacking & ~held
        split = wants_split & (len(v["checkpoint"]) == 0)
        die = (d_new <= dmin) & (spare | (pressure > v["die_above"])) & ~lacking & ~held
        gone: list[np.ndarray] = []
        tops = bodies.col("pos")[top_rows, :2]
        for k, col in enumerate(cols):
            wait = col._values["waiting"]
            # a column that wants to split while a trial's checkpoint stands waits too,
            # though it does not split: the forest goes back once it has waited
            # (``_after_thinning``), and it must not wait for ever unseen
            new_wait = wait + dt if (wants_split[k] or die[k]) else 0.0
            needed = v["patience"] * (2.0 if wants_split[k] else 1.0)
            if new_wait < needed or new_wait == 0 or not (split[k] or die[k]):
                if new_wait != wait:
                    col.set_property("waiting", new_wait)
                continue
            if die[k] and self._near(tops[k], gone):
                continue  # a neighbour goes this step; wait and look again
            col.set_property("waiting", 0.0)
            self.set_property("last_event", model.time)
            if split[k]:
                self._split(col, bodies, top_rows[k], foot_rows[k])
            else:
                gone.append(tops[k])
                self.remove_column(col)
        if v["thin_out"] and not gone and model.time == v["last_sense"] and (
                (v["thinning"] == "waiting" and self._calm() and not lacking.any())
                or (v["thinning"] == "on" and model.time - v["last_event"] >= v["patience"])):
            if v["carried"] >= v["thin_carried"]:
                self._thin(cols, top_rows, foot_rows, tops, held)
            elif v["thinning"] == "waiting":  # short of cover: the columns grow first
                self.set_property("thinning", "on")
                self.set_property("thin_started", model.time)
            elif self._calm() and not self._mend(cols, top_rows, foot_rows):
                self.set_property("thinning", "done")  # short, calm, and nothing to mend
        elif v["thinning"] == "done" and not gone and model.time == v["last_sense"]:
            self._after_thinning(cols, top_rows, foot_rows, held, wants_split)

    def _thin(self, cols: list[Column], top_rows: np.ndarray, foot_rows: np.ndarray,
              tops: np.ndarray, held: np.ndarray) -> None:
        """Remove the columns whose slab their neighbours could carry at the largest size
        (least loss first, one per neighbourhood), so the forest does not keep more columns
        than it needs; the neighbours, now short of cover, grow into the gap. Where a
        column had to split since the thinning began, the forest is as thin as it can be:
        nothing near it is removed."""
        v = self._values
        model = self.model
        if v["thinning"] == "waiting":
            self.set_property("thinning", "on")
            self.set_property("thin_started", model.time)
        loss = np.array([c._values["loss"] for c in cols])
        young = np.array([c._values["born"] > v["thin_started"] for c in cols])
        ok = (loss <= v["thin_loss"]) & ~held & ~young
        for k in np.flatnonzero(ok) if young.any() else ():
            ok[k] = not self._near(tops[k], tops[young])
        candidates = np.flatnonzero(ok)
        if not candidates.size:
            # the neighbours have grown into the last gaps: no more. Within 0.2 % of the
            # carried limit the columns growing into the last bare bits keep the forest
            # from counting as calm, and nothing could go anyway
            if self._calm() or v["carried"] < v["thin_carried"] + NEAR_LIMIT:
                self.set_property("thinning", "done")
            return
        self.set_property("carried_forest", self._checkpoint(cols, top_rows, foot_rows))
        gone: list[np.ndarray] = []
        # the share of the slab that may still go bare, were every loss to stay uncarried
        spare = (v["carried"] - v["thin_carried"]) * len(self.slab_samples())
        spare *= v["sample_spacing"] ** 2
        for k in candidates[np.argsort(loss[candidates], kind="stable")].tolist():
            if self._near(tops[k], gone) or (gone and loss[k] > spare):
                continue
            spare -= loss[k]
            gone.append(tops[k])
            self.remove_column(cols[k])
        self.set_property("last_event", model.time)

    def _after_thinning(self, cols: list[Column], top_rows: np.ndarray,
                        foot_rows: np.ndarray, held: np.ndarray,
                        wants_split: np.ndarray) -> None:
        """Once thinned: judge the trial under way when the forest is at rest (or after
        three calm times); mend a forest at rest short of cover; or, at rest and carrying
        the slab, take the column of least loss out on trial (``thin_trials``).
        ``wants_split``: the columns at the largest size that cannot cover their cell."""
        v = self._values
        now = self.model.time
        enough = v["carried"] >= v["thin_carried"] + SENSING_MARGIN
        if v["trial_started"] >= 0:
            at_rest = self._at_rest(wants_split)
            # a column that would have split without the checkpoint (it waited as long
            # as a split does) is the trial's answer at once: the forest needs one more
            would_split = (wants_split & self._waited(cols, 2.0)).any()
            if not (at_rest or would_split) and now - v["trial_started"] < 3 * v["calm_time"]:
                return
            # judged at rest (or after three calm times, a failure). A forest that passed
            # is at rest and carries the slab: its column stays gone, the checkpoint stays
            # to go back to, and the next trial need not wait. One put back is sensed
            # again first and comes to rest with its own sizes (a mend on the failed
            # forest's reading would split a column it does not need)
            if not (at_rest and enough and len(cols) < len(v["checkpoint"])):
                self._put_back()
            self.set_property("trial_started", -1.0)
        elif len(v["checkpoint"]) and ((not enough and self._calm(v["patience"]))
                                       or (wants_split & self._waited(cols)).any()):
            # the forest a trial left (its checkpoint the forest before) drifted short
            # of cover or wants to split: back
            self._put_back()
        elif not enough:
            if self._calm(v["patience"]):  # at rest short of cover: mend it
                self._mend(cols, top_rows, foot_rows)
        elif self._trials_left(cols) and self._at_rest(wants_split):
            loss = np.array([c._values["loss"] for c in cols])
            untried = np.array([not c._values["tried"] for c in cols]) & ~held
            k = int(np.argmin(np.where(untried, loss, np.inf)))
            checkpoint = self._checkpoint(cols, top_rows, foot_rows)
            checkpoint[k, CHECKPOINT.index("tried")] = 1.0  # not tried again if put back
            self.set_property("checkpoint", checkpoint)
            self.set_property("trial_started", now)
            self.set_property("last_event", now)
            self.remove_column(cols[k])

    def _at_rest(self, wants_split: np.ndarray) -> bool:
        """At rest as a settled run is (calm, kinetic energy per free body under the
        model's tolerance), no column still changing size and none wanting to split."""
        if not self._calm() or self._resized or wants_split.any():
            return False
        world = self.model.world
        return world.kinetic_energy() / max(world.free_count(), 1) <= self.model.tolerance

    def _waited(self, cols: list[Column], times: float = 1.0) -> np.ndarray:
        """Per column: its split or die condition has held for ``times`` ``patience``."""
        waiting = np.array([c._values["waiting"] for c in cols])
        return waiting >= times * self._values["patience"]

    def _put_back(self) -> None:
        """The trial failed: the forest as the checkpoint holds it, one failure more."""
        self._go_back("checkpoint")
        self.set_property("trials_failed", self._values["trials_failed"] + 1)

    def _go_back(self, name: str) -> None:
        """Put the forest back as its saved property ``name`` holds it, then empty that;
        an event, and sensed again at once (the carried share of the forest it replaces
        would set it growing towards that one's holes for a second)."""
        self._restore(self._values[name])
        self.set_property(name, _no_forest())
        self.set_property("last_event", self.model.time)
        self.set_property("last_sense", -1e9)

    def _trials_left(self, cols: list[Column]) -> bool:
        """Whether a column may still go on trial (``thin_trials``)."""
        v = self._values
        return (v["trials_failed"] < v["thin_trials"] and v["thinning"] != "waiting"
                and any(not (c._values["tried"] or c._values["fixed"]) for c in cols))

    def _checkpoint(self, cols: list[Column], top_rows: np.ndarray,
                    foot_rows: np.ndarray) -> np.ndarray:
        """The forest as it stands, a row of ``CHECKPOINT`` per column."""
        bodies = self.model.world.bodies
        pos, vel = bodies.col("pos"), bodies.col("vel")
        props = np.array([[c._values[key] for key in CHECKPOINT_PROPS] for c in cols],
                         dtype=np.float64).reshape(len(cols), -1)
        hole = np.array([c._values["hole"][:2] for c in cols]).reshape(-1, 2)
        cell = np.array([c._values["cell_centre"][:2] for c in cols]).reshape(-1, 2)
        uid = np.array([c.uid for c in cols], dtype=np.float64)[:, None]
        return np.hstack([uid, pos[top_rows], vel[top_rows], pos[foot_rows], vel[foot_rows],
                          props, hole, cell])

    def _restore(self, checkpoint: np.ndarray) -> None:
        """Put the forest back as ``checkpoint`` holds it: the columns that went since
        come back, every column's top and foot, size and sensed state as they were."""
        cols, top_rows, foot_rows = self.column_list()
        recorded = {int(uid) for uid in checkpoint[:, 0]}
        at = {key: CHECKPOINT.index(key) for key in CHECKPOINT}
        top, foot = slice(at["top_x"], at["top_x"] + 3), slice(at["foot_x"], at["foot_x"] + 3)
        top_v = slice(at["top_vx"], at["top_vx"] + 3)
        foot_v = slice(at["foot_vx"], at["foot_vx"] + 3)
        bodies = self.model.world.bodies
        pos, vel = bodies.col("pos"), bodies.col("vel")
        by_uid = {}
        for k, col in enumerate(cols):
            if col.uid in recorded:
                by_uid[col.uid] = (col, top_rows[k], foot_rows[k])
            else:
                self.remove_column(col)
        for row in checkpoint:
            found = by_uid.get(int(row[0]))
            if found is None:  # gone since: it comes back (as a new column)
                col = self.add_column(row[top][:2], float(row[at["diameter"]]), row[foot][:2])
                col.top.velocity, col.foot.velocity = row[top_v], row[foot_v]
            else:
                col, t, f = found
                pos[t], vel[t], pos[f], vel[f] = row[top], row[top_v], row[foot], row[foot_v]
                # the radii too: the next step's pushes and clearances are the forest's
                # as it stood (they follow the diameters only at the next update)
                self._size_bodies(t, f, row[at["diameter"]])
            for key in CHECKPOINT_PROPS:
                value = float(row[at[key]])
                col.set_property(key, bool(value) if key == "tried" else value)
            col.set_property("hole", (row[at["hole_x"]], row[at["hole_y"]], 0.0))
            col.set_property("cell_centre", (row[at["cell_x"]], row[at["cell_y"]], 0.0))
            # not in the checkpoint: none shrinks until its cell is measured again
            col.set_property("sole_reach", self._values["bearing_radius_per_diameter"]
                             * float(row[at["diameter"]]))

    def _mend(self, cols: list[Column], top_rows: np.ndarray, foot_rows: np.ndarray) -> bool:
        """Split the column with the most bare slab of those that cannot grow, if the
        mends so far leave room (``mend_share``); else go back to ``carried_forest`` if
        there is one (the thinning is then done); whether it did either. A thinned forest
        that came to rest short of cover has too few columns for its holes: no move
        closes one without opening another. One at a time: the forest closes the smaller
        holes itself once a split has pushed its neighbours around."""
        uncovered = np.array([c._values["uncovered"] for c in cols])
        stuck = self._stuck(cols, uncovered)
        if not (stuck.any() and self._room_to_mend(cols)):
            return self._go_back_to_carried()
        k = int(np.argmax(np.where(stuck, uncovered, -1.0)))
        self.set_property("mends", self._values["mends"] + 1)
        self.set_property("last_event", self.model.time)
        self._split(cols[k], self.model.world.bodies, top_rows[k], foot_rows[k])
        return True

    def _go_back_to_carried(self) -> bool:
        """Put the forest back as ``carried_forest`` holds it (then emptied) and end the
        thinning; whether there was one."""
        if not len(self._values["carried_forest"]):
            return False
        self._go_back("carried_forest")
        self.set_property("thinning", "done")
        return True

    def _stuck(self, cols: list[Column], uncovered: np.ndarray) -> np.ndarray:
        """Per column of ``cols``: stuck (``stuck_columns``) at its own diameter."""
        v = self._values
        tops = self.model.world.bodies.col("pos")[self.column_list()[1], :2]
        room = self._room(tops, v["min_diameter"], v["max_diameter"])
        return stuck_columns(uncovered, np.array([c._values["diameter"] for c in cols]),
                             v["max_diameter"] if room is None else room)

    def _room_to_mend(self, cols: list[Column]) -> bool:
        """Whether the mends so far leave room for one more (``mend_share``)."""
        v = self._values
        return v["mends"] < max(MENDS_AT_LEAST, math.floor(v["mend_share"] * len(cols)))

    def _mendable(self, cols: list[Column]) -> bool:
        """Whether a column is stuck and the mends so far leave room for one more."""
        uncovered = np.array([c._values["uncovered"] for c in cols])
        return self._room_to_mend(cols) and bool(self._stuck(cols, uncovered).any())

    def pull_goals(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Where ``CellPull`` draws the tops: the body rows of the free tops, their goals
        (plan x, y, m) and the pull (1/s^2). A top is drawn towards the centre of
        its cell (Lloyd's relaxation); a stuck one (the slab short of cover, some of its
        cell bare, and it at the largest size) towards its bare slab instead. No top is
        drawn anywhere before the cells are measured (a state saved before they were)."""
        v = self._values
        cols, top_rows, _ = self.column_list()
        if not v["cell_pull"] or not cols or v["cells_sensed"] != v["last_sense"]:
            return _NO_PULL
        key = (self._version, v["last_sense"])
        if self._goals is None or self._goals[0] != key:
            cell = np.array([c._values["cell_centre"][:2] for c in cols])
            hole = np.array([c._values["hole"][:2] for c in cols])
            uncovered = np.array([c._values["uncovered"] for c in cols])
            held = np.array([c._values["fixed"] for c in cols])
            self._goals = (key, cell, hole, uncovered, held)
        _, cell, hole, uncovered, held = self._goals
        goals = cell
        if self._short() and self._room_to_mend(cols):
            goals = np.where(self._stuck(cols, uncovered)[:, None], hole, cell)
        free = ~held
        return top_rows[free], goals[free], v["cell_pull"]

    def _short(self) -> bool:
        """Whether the thinning has begun and the slab is carried less than it must be."""
        v = self._values
        return v["thinning"] != "waiting" and v["carried"] < v["thin_carried"]

    def _largest_radius(self) -> float:
        """The bearing radius (m) of a column of the largest diameter."""
        return self._values["bearing_radius_per_diameter"] * self._values["max_diameter"]

    def _near(self, point: np.ndarray, others: Any) -> bool:
        """Whether plan ``point`` lies within one neighbourhood (two of the largest bearing
        radii) of any of ``others``: there, only one column goes at a time."""
        reach = 2 * self._largest_radius()
        return any(math.hypot(*(point - other)) < reach for other in others)

    def slab_samples(self) -> np.ndarray:
        """Grid points (m) on the slab, ``sample_spacing`` apart, that some column could
        carry under the swarm's rules (derived from the habitat). Slab no column may reach
        (beside a wide path, say) is no column's load: counted, it would have the columns
        beside it split and die for ever; ``metrics.measure`` still counts it as bare."""
        def samples(plan: Any) -> np.ndarray:
            points = plan.sample(self._values["sample_spacing"])
            return points[shapely.contains_xy(reach.swarm_carriable(plan), points)]

        return self._derived_from("samples", samples)

    def _derived_from(self, name: str, make: Any) -> Any:
        """``make(plan)`` for the habitat's plan with the swarm's own column limits (which
        ``--set swarm.max_diameter=...`` may have changed), kept until either changes."""
        plan = self.model.find("habitat").plan()
        v = self._values
        limits = {key: v[key] for key in ("min_diameter", "max_diameter", "max_tilt_deg",
                                          "bearing_radius_per_diameter")}
        key = (v["height"], v["sample_spacing"], *limits.values())
        kept = self._derived.get(name)
        if kept is None or kept[0][0] is not plan or kept[0][1:] != key:
            own = dataclasses.replace(plan, height=v["height"], columns=limits)
            self._derived[name] = kept = ((plan, *key), make(own))
        return kept[1]

    def _sense(self, cols: list[Column], tops: np.ndarray, d: np.ndarray) -> None:
        """Measure every column's cell of the slab from the slab samples: its uncovered
        load, sole load and loss (m^2), its centre and the centre of its bare part."""
        v = self._values
        self.set_property("last_sense", self.model.time)
        self.set_property("cells_sensed", self.model.time)
        samples = self.slab_samples()
        # the slab each column carries that no neighbour could, grown to its largest
        # and moved in by what it spares: the largest radius less the farthest slab that
        # only it carries
        sums = cell_sums(samples, tops, v["bearing_radius_per_diameter"] * d,
                         v["thin_reach"] * self._largest_radius(), v["thin_slack"])
        self.set_property("carried", 1.0 - sums.bare_total / len(samples)
                          if len(samples) else 0.0)
        cell = v["sample_spacing"] ** 2
        for k, col in enumerate(cols):
            values = col._values
            for key, count in (("loss", sums.loss[k]), ("uncovered", sums.bare[k]),
                               ("sole_load", sums.sole[k])):
                if values[key] != count * cell:
                    col.set_property(key, float(count * cell))
            if values["sole_reach"] != sums.needed[k]:
                col.set_property("sole_reach", float(sums.needed[k]))
            for key, there, point in (("hole", sums.bare[k], sums.hole[k]),
                                      ("cell_centre", sums.size[k], sums.centre[k])):
                was = values[key]
                if there and (was[0] != point[0] or was[1] != point[1]):
                    col.set_property(key, (point[0], point[1], 0.0))

    def _room(self, tops: np.ndarray, dmin: float, dmax: float) -> np.ndarray | None:
        """Per top at plan ``tops`` (N, 2): the largest diameter (m) it has room for
        (``reach.RoomGrid``, at least ``dmin``), or None where the habitat caps nothing."""
        grid = self._derived_from("room", reach.room_grid)
        if grid is None or not len(tops):
            return None
        return np.clip(grid.at(tops), dmin, dmax)

    def _standing_near(self, point: np.ndarray, hole: np.ndarray,
                       step: float) -> np.ndarray | None:
        """Where a new top of the smallest column goes instead of plan ``point`` (m), or
        None: ``point`` lies where no top may stand (under a wide path, say), and the hard
        limits would push it back to a place more than ``step`` (m) further from ``hole``
        than the place nearest ``hole`` where it may stand, which it goes to. Without
        this, slab beyond a wide path would never get a column."""
        region = self._derived_from("stand", lambda plan: reach.swarm_top_region(
            plan, plan.columns["min_diameter"]).buffer(-1e-6))  # off the very edge
        if region.is_empty or shapely.contains_xy(region, *point):
            return None
        target = shapely.Point(*hole)
        pushed = shapely.ops.nearest_points(region, shapely.Point(*point))[0]
        nearest = shapely.ops.nearest_points(region, target)[0]
        if pushed.distance(target) <= nearest.distance(target) + step:
            return None
        return np.array([nearest.x, nearest.y])

    def _split(self, col: Column, bodies: Any, top_row: int, foot_row: int) -> None:
        """Two columns of the smallest size: one in its place, one towards its hole."""
        dmin = self._values["min_diameter"]
        reach = self._values["bearing_radius_per_diameter"] * dmin
        top = bodies.col("pos")[top_row, :2].copy()
        foot = bodies.col("pos")[foot_row, :2].copy()
        towards = np.asarray(col._values["hole"][:2]) - top
        length = float(np.hypot(*towards))
        if length < 1e-9:  # no hole to go to: a random direction from the model's generator
            angle = self.model.rng.uniform(0.0, 2 * math.pi)
            towards, length = np.array([math.cos(angle), math.sin(angle)]), 1.0
        step = towards / length * min(length, 2 * reach)
        landing = self._standing_near(top + step, top + towards, 2 * reach)
        if landing is not None:  # beyond a path, say: where it may stand nearest its hole
            step = landing - top
        self.remove_column(col)
        self.add_column(top, dmin, foot)
        self.add_column(top + step, dmin, foot + step)

    def _size_bodies(self, top_rows: Any, foot_rows: Any, d: Any) -> None:
        """Give the tops (body rows, or one row) their bearing radius and the feet half
        the diameter ``d`` (m)."""
        radius = self.model.world.bodies.col("radius")
        radius[top_rows] = self._values["bearing_radius_per_diameter"] * d
        radius[foot_rows] = d / 2

    def _limit_tilt(self, top_rows: np.ndarray, foot_rows: np.ndarray,
                    held: np.ndarray) -> None:
        """Hold every column within the maximum tilt: move a foot that strayed too far.
        A foot so moved may land within a hard limit (a path's clearance): the world's
        limits then put it back, and the top of a column still leaning too far moves
        over its foot instead. Once all are made, each end moved loses its speed against
        its move, as with the world's limits (``limits.follow_moves``): a top held over a
        foot that a path holds stops."""
        world = self.model.world
        with world.following_moves():
            if self._tilt_once(top_rows, foot_rows, held, top_rows, foot_rows):
                world.hold_limits()
                self._tilt_once(top_rows, foot_rows, held, foot_rows, top_rows)

    def _tilt_once(self, top_rows: np.ndarray, foot_rows: np.ndarray, held: np.ndarray,
                   fixed_end: np.ndarray, moved_end: np.ndarray) -> bool:
        """Move the ``moved_end`` of every column leaning more than the maximum tilt to
        within it of its ``fixed_end`` (positions only); whether any."""
        pos = self.model.world.bodies.col("pos")
        height = np.abs(pos[top_rows, 2] - pos[foot_rows, 2])
        allowed = height * math.tan(math.radians(self._values["max_tilt_deg"]))
        offset = pos[moved_end, :2] - pos[fixed_end, :2]
        length = np.linalg.norm(offset, axis=1)
        over = np.flatnonzero((length > allowed) & ~held)
        if not over.size:
            return False
        unit = offset[over] / length[over][:, None]
        pos[moved_end[over], :2] = pos[fixed_end[over], :2] + unit * allowed[over][:, None]
        return True

    def phase(self) -> str:
        """settling (columns still split, die or change size), thinning (removing the
        columns the slab does not need, or one on trial) or settled."""
        if self.settled():
            return "settled"
        thinning = self._values["thinning"] == "on" or self._values["trial_started"] >= 0
        return "thinning" if thinning else "settling"

    def settled(self) -> bool:
        """Nobody split or died for ``calm_time``, hardly anyone still changes size, and
        the thinning out (if on) has begun: it removes columns every ``patience``
        seconds, so a calm after it began means no column could go. A forest short of
        cover has settled only once the thinning is done and nothing is left to mend."""
        v = self._values
        if not self._calm():
            return False
        if not v["thin_out"]:
            return True
        if v["thinning"] == "waiting" or v["trial_started"] >= 0:
            return False
        cols = self.column_list()[0]
        if v["carried"] >= v["thin_carried"] + SENSING_MARGIN:
            return not self._trials_left(cols)  # carried: settled once no trial is left
        # a thinned forest short of cover has settled once it has nothing left to mend
        # and no carried forest to go back to
        return (v["thinning"] == "done" and not self._mendable(cols)
                and not len(v["carried_forest"]))

    def _calm(self, wait: float | None = None) -> bool:
        """Hardly anyone changes size, and nobody split or died for ``wait`` seconds
        (``calm_time`` if None)."""
        v = self._values
        count = len(self.column_list()[0])
        restless = self._resized <= math.floor(v["restless_share"] * count)
        wait = v["calm_time"] if wait is None else wait
        return restless and self.model.time - v["last_event"] >= wait

    def metrics(self) -> dict[str, Any]:
        from zora.apps.twister.metrics import measure

        return measure(self.model)

    def targets(self) -> list[zora.Target]:
        """The slab carried (99 %), no rule broken, at most 1.2 times the columns of the
        covering bound."""
        return [zora.Target("carried_share", "min", CARRIED_AIM),
                zora.Target("violations", "max", 0),
                zora.Target("economy", "max", 1.2)]

    def preview(self, ax: Any) -> None:
        """Draw the plan: slab, openings, joints, paths, bearing circles and columns."""
        from matplotlib.collections import PatchCollection
        from matplotlib.patches import Circle, Polygon

        from zora.apps.twister.metrics import column_table

        plan = self.model.find("habitat").plan()
        ax.add_patch(Polygon(plan.outline, closed=True, color="#e8e8e8"))
        for opening in plan.openings:
            ax.add_patch(Polygon(opening, closed=True, color="white"))
        for joint in plan.joints:
            ax.plot(*joint.T, "--", color="#66a", lw=0.6)
        for path in plan.paths:  # at its width in metres (a line width is in points)
            for ring in path.outlines():
                ax.add_patch(Polygon(ring, closed=True, color="#f0b060", alpha=0.5, lw=0))
        t = column_table(self.model)
        circles = [Circle(xy, r) for xy, r in zip(t["top"][:, :2], t["bearing_radius"],
                                                    strict=True)]
        ax.add_collection(PatchCollection(circles, facecolor="none", edgecolor="#3a7",
                                          linewidths=0.4))
        ax.plot(t["foot"][:, 0], t["foot"][:, 1], ".", ms=2, color="#a33")
        x0, y0, x1, y1 = plan.bounds()
        ax.set_xlim(x0 - 2, x1 + 2)
        ax.set_ylim(y0 - 2, y1 + 2)


def stuck_columns(uncovered: np.ndarray, diameter: np.ndarray,
                  max_diameter: float) -> np.ndarray:
    """Per column: some of its cell is bare (``uncovered`` m^2), and it cannot grow."""
    return (uncovered > 0.0) & (diameter >= max_diameter)
