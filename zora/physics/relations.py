"""Relations: components that apply forces to bodies.

Two ways to write one:

* **table-backed local relations** (``LocalRelation``, e.g. Spring, Magnet) keep one row per
  pair of bodies in a table of their class; the class supplies ``compile_table`` (rows and
  adjacency, once per structural change) and ``batch_forces`` (one kernel for all rows);
* **per-instance relations** (``Relation`` with ``per_instance = True``, e.g. Gravity,
  ViscousDrag, or a user's prototype) implement ``add_forces(world, state)``; they are
  simple to write and fine for a handful of instances.

An endpoint or target may be a group: the relation then applies to each of its members,
and follows the group when members come and go.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from zora.core.component import Component, _readonly
from zora.core.errors import StaleHandleError
from zora.core.group import Group
from zora.core.properties import Property, properties_of
from zora.physics.bodies import Body, ParticleGroup, RigidBody, body_ids
from zora.physics.stability import Stiffness
from zora.physics.table import ColumnSpec, Table
from zora.physics.world import State, World


class Relation(Component):
    """Base of everything that applies forces."""

    per_instance: ClassVar[bool] = False  # implements add_forces (else table-backed)
    linear_field: ClassVar[bool] = False  # acts through the per-body field arrays
    pushes: ClassVar[bool] = False  # records the pushing forces in the bodies' pressure
    _attach_phase = 1

    def _attach(self, model: Any) -> None:
        super()._attach(model)
        self._world: World = model.world
        self._world.owners[self._uid] = self
        self._world.add_relation(self)

    def _detach(self) -> None:
        world = getattr(self, "_world", None)
        if world is not None:
            world.remove_relation(self)
            world.owners.pop(self._uid, None)
        super()._detach()

    def _refresh(self) -> None:
        """Before compilation: bring derived rows up to date (group endpoints)."""

    def _compile(self, world: World) -> None:
        """After a structural change: cache whatever rows this relation needs."""

    def add_forces(self, world: World, state: State) -> None:
        """Per-instance relations add their forces to ``state.force`` here."""
        raise NotImplementedError(f"{type(self).__name__} must implement add_forces")

    def stiffness_pairs(self, world: World) -> list[Stiffness]:
        """A per-instance relation's largest stiffness (N/m) between the bodies it acts on,
        or between each and a fixed point, while it acts, one record per force law: what
        limits the time step (``physics/stability.py``). None for gravity, say."""
        return []

    def _bodies_removed(self, table: Table, row_ids: np.ndarray) -> None:
        table.remove(row_ids)


class GlobalRelation(Relation):
    """A relation of one body or group with the world (gravity, drag)."""

    per_instance = True
    target = Property("ref", None, ref_type=Component, doc="the body or group it acts on")

    def __init__(self, target: Component, name: str | None = None, **props: Any) -> None:
        super().__init__(name, target=target, **props)
        self._rows = np.zeros(0, dtype=np.int64)

    def _compile(self, world: World) -> None:
        target = self._values["target"]
        self._rows = world.bodies.rows(body_ids(target)) if target is not None else self._rows

    @property
    def rows(self) -> np.ndarray:
        """Body rows the relation acts on (valid after the world compiled)."""
        return self._rows


def _endpoint_ids(endpoint: Component) -> tuple[np.ndarray, bool]:
    """Body ids of an endpoint and whether it is a group."""
    if isinstance(endpoint, Body):
        return endpoint.body_ids(), False
    if isinstance(endpoint, ParticleGroup | Group):
        return body_ids(endpoint), True
    raise ValueError(f"{endpoint.label} cannot be a relation endpoint")


class LocalRelation(Relation):
    """A table-backed relation between two bodies, or between each member of a group and a body.

    Anchors are points in a rigid body's own frame (m) where the relation attaches; they
    must be zero on particles, which have no frame.
    """

    columns: ClassVar[dict[str, ColumnSpec]] = {
        "a": (np.int64, (), -1),
        "b": (np.int64, (), -1),
        "owner": (np.int64, (), -1),
        "anchor_a": (np.float64, (3,), 0.0),
        "anchor_b": (np.float64, (3,), 0.0),
    }
    table_class: ClassVar[type] = None  # the class whose table holds the rows

    a = Property("ref", None, ref_type=Component, doc="first endpoint (a body or a group)")
    b = Property("ref", None, ref_type=Component, doc="second endpoint (a body or a group)")
    anchor_a = Property("vec3", (0.0, 0.0, 0.0), unit="m", field="anchor_a",
                        doc="attachment point in a's body frame")
    anchor_b = Property("vec3", (0.0, 0.0, 0.0), unit="m", field="anchor_b",
                        doc="attachment point in b's body frame")

    def __init_subclass__(cls, **kwargs: Any) -> None:
        # each row parameter also has a per-pair array, pair_<column>, for a group endpoint
        for prop in properties_of(cls).values():
            name = f"pair_{prop.field}"
            if prop.field is None or prop.kind == "array" or hasattr(cls, name):
                continue
            pair = Property("array", shape=(None, *cls.columns[prop.field][1]), unit=prop.unit,
                            min=prop.min, max=prop.max, field=prop.field,
                            doc=f"{prop.doc}, per pair (an endpoint is a group)")
            setattr(cls, name, pair)
            pair.__set_name__(cls, name)
        super().__init_subclass__(**kwargs)
        if "table_class" not in cls.__dict__:
            cls.table_class = cls

    def __init__(self, a: Component, b: Component, name: str | None = None,
                 **props: Any) -> None:
        self._row_ids = np.zeros(0, dtype=np.int64)
        self._params: dict[str, Any] = {}  # the parameters every new row gets
        self._stale = False
        self._unsubscribe: list[Any] = []
        self._table: Table | None = None
        for prop in self._props.values():
            if prop.field is not None and prop.default is not None:
                self._params[prop.name] = prop.validate(prop.default, type(self).__name__)
        super().__init__(name, a=a, b=b, **props)

    # -- storage: the parameters, and the rows made from them once attached ------------------

    def _prop_get(self, prop: Property) -> Any:
        if prop.field is None:
            return super()._prop_get(prop)
        if prop.kind == "array":
            if not self._per_pair():
                return None
            return self._table.col(prop.field)[self._table.rows(self._row_ids)]
        if self._table is not None and self._row_ids.size:
            try:
                row = self._table.row(int(self._row_ids[0]))
            except KeyError:
                raise StaleHandleError(f"{self.label} was removed from its model") from None
            value = self._table.col(prop.field)[row]
            return _readonly(float(value) if value.ndim == 0 else value.copy())
        if self._removed:
            raise StaleHandleError(f"{self.label} was removed from its model")
        return _readonly(self._params.get(prop.name))

    def _prop_set(self, prop: Property, value: Any) -> None:
        if prop.field is None:
            super()._prop_set(prop, value)
            return
        if self._removed:
            raise StaleHandleError(f"{self.label} was removed from its model")
        if prop.kind == "array":
            if not self._per_pair():
                raise ValueError(f"{self.label}.{prop.name}: per-pair values need a group "
                                 f"endpoint and the relation in a model")
            self._table.write(prop.field, self._table.rows(self._row_ids),
                              prop.fit(value, len(self._row_ids), self))
            return
        self._params[prop.name] = value
        if self._table is not None and self._row_ids.size:
            self._table.write(prop.field, self._table.rows(self._row_ids), value)

    # -- rows ---------------------------------------------------------------------------------

    def _pairs(self) -> tuple[np.ndarray, np.ndarray]:
        a_ids, a_group = _endpoint_ids(self._values["a"])
        b_ids, b_group = _endpoint_ids(self._values["b"])
        if a_group and b_group:
            raise ValueError(f"{self.label}: at most one endpoint may be a group")
        if a_group:
            b_ids = np.repeat(b_ids, len(a_ids))
        elif b_group:
            a_ids = np.repeat(a_ids, len(b_ids))
        return a_ids, b_ids

    def _attach(self, model: Any) -> None:
        super()._attach(model)
        self._table = self._world.table(self.table_class)
        for key in ("a", "b"):
            endpoint = self._values[key]
            if isinstance(endpoint, Group):
                self._unsubscribe.append(endpoint.observe_members(self._mark_stale))
        self._create_rows()

    def _mark_stale(self, group: Group) -> None:
        self._stale = True

    def _refresh(self) -> None:
        """Follow a group endpoint's members: rows of pairs that stay keep their values
        (a rest length taken from the distance at the time, say); rows of members that
        left go, members that came get new rows; the rows follow the group's order."""
        if not self._stale:
            return
        self._stale = False
        table = self._table
        a_ids, b_ids = self._pairs()
        old = self._row_ids[table.alive(self._row_ids)]
        rows = table.rows(old)
        have = dict(zip(zip(table.col("a")[rows].tolist(), table.col("b")[rows].tolist(),
                            strict=True), old.tolist(), strict=True))
        ids = np.array([have.pop(pair, -1) for pair in
                        zip(a_ids.tolist(), b_ids.tolist(), strict=True)], dtype=np.int64)
        if have:  # members that left
            table.remove(np.fromiter(have.values(), dtype=np.int64))
        fresh = ids < 0  # members that came
        if fresh.any():
            ids[fresh] = self._add_rows(a_ids[fresh], b_ids[fresh])
        self._row_ids = ids

    def _create_rows(self) -> None:
        self._row_ids = self._add_rows(*self._pairs())

    def _add_rows(self, a_ids: np.ndarray, b_ids: np.ndarray) -> np.ndarray:
        """New rows for the pairs (a_ids[k], b_ids[k]) with the relation's values."""
        values = {p.field: v for p, v in ((self._props[k], v) for k, v in self._params.items())
                  if v is not None}
        for key, endpoint in (("anchor_a", self._values["a"]), ("anchor_b", self._values["b"])):
            anchor = values.get(key)
            if anchor is not None and np.any(anchor) and not isinstance(endpoint, RigidBody):
                raise ValueError(f"{self.label}: {key} needs a rigid body endpoint; "
                                 f"{endpoint.label} has no frame")
        ids = self._table.add(len(a_ids), a=a_ids, b=b_ids, owner=self._uid, **values)
        self._fill_defaults(self._table.rows(ids))
        return ids

    def _fill_defaults(self, rows: np.ndarray) -> None:
        """Fill parameters left unset (e.g. rest length from the current distance)."""

    def _bodies_removed(self, table: Table, row_ids: np.ndarray) -> None:
        table.remove(row_ids)
        self._row_ids = self._row_ids[~np.isin(self._row_ids, row_ids)]
        a, b = self._values["a"], self._values["b"]
        if not isinstance(a, Group) and not isinstance(b, Group) and self._parent is not None:
            self._parent._do_remove(self)  # a pair relation dies with either body

    def _detach(self) -> None:
        for stop in self._unsubscribe:
            stop()
        self._unsubscribe = []
        if self._table is not None and self._row_ids.size:
            self._table.remove(self._row_ids[self._table.alive(self._row_ids)])
        self._row_ids = np.zeros(0, dtype=np.int64)
        super()._detach()

    def _owned_ids(self) -> np.ndarray:
        return self._row_ids

    # -- the class's kernels: the engine calls these for the whole table at once --------------

    @classmethod
    def compile_table(cls, world: World, table: Table) -> Any:
        """After a structural change: what ``batch_forces`` needs (the plan; default: the
        body rows of both ends)."""
        return world.bodies.rows(table.col("a")), world.bodies.rows(table.col("b"))

    @classmethod
    def batch_forces(cls, world: World, table: Table, plan: Any, state: State,
                     fused: bool = False) -> None:
        """Add the forces (and torques) of every row to ``state``; with ``fused`` leave out
        the terms ``fused_terms`` gives (the integration kernel sums those). Every
        table-backed relation class defines it: the base has no force law to apply."""
        raise NotImplementedError(f"{cls.__name__} must implement batch_forces")

    @classmethod
    def table_stiffness(cls, world: World, table: Table, plan: Any) -> Stiffness | None:
        """The largest stiffness (N/m) each row can put between its two bodies while it
        acts, for the time step's limit (``physics/stability.py``); None: none."""
        return None

    @classmethod
    def fuses(cls, plan: Any) -> bool:
        """Whether the class offers per-pair terms (``fused_terms``) for the integration
        kernel to sum; at most one class in a world is fused, the first that offers."""
        return False

    @classmethod
    def fused_terms(cls, world: World, table: Table, plan: Any, pos: np.ndarray,
                    vel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(indptr, entry, terms) at state (pos, vel), as ``physics/csr.py`` describes;
        called only for a class whose ``fuses`` is true, which must define both."""
        raise NotImplementedError(f"{cls.__name__}.fuses is true but it defines no "
                                  f"fused_terms")

    @classmethod
    def accumulates(cls, plan: Any, fused: bool) -> bool:
        """Whether ``batch_forces`` adds anything to the force accumulator (when
        ``fused``, beyond the fused terms)."""
        return True

    def _per_pair(self) -> bool:
        """Whether the rows may differ per pair: an endpoint is a group (in a model)."""
        return self._table is not None and any(
            isinstance(self._values.get(k), Group) for k in ("a", "b"))

    def __len__(self) -> int:
        """How many body pairs the relation currently joins."""
        return int(self._row_ids.size)

    def segments(self) -> np.ndarray:
        """(L, 2, 3) world positions (m) of both anchor points of every pair."""
        pa, pb = self._endpoint_points(self._table.rows(self._row_ids))
        return np.stack([pa, pb], axis=1)

    def _endpoint_points(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions (m) of the anchor points of ``rows``."""
        from zora.physics.rotation import rotate

        w = self._world
        t = self._table
        a_rows = w.bodies.rows(t.col("a")[rows])
        b_rows = w.bodies.rows(t.col("b")[rows])
        pos, q = w.bodies.col("pos"), w.bodies.col("q")
        pa = pos[a_rows].copy()
        pb = pos[b_rows].copy()
        for k, r in enumerate(rows):
            if np.any(t.col("anchor_a")[r]):
                pa[k] += rotate(q[a_rows[k]], t.col("anchor_a")[r])
            if np.any(t.col("anchor_b")[r]):
                pb[k] += rotate(q[b_rows[k]], t.col("anchor_b")[r])
        return pa, pb
