"""Bodies: particles and rigid bodies, as handles over rows of a body table.

A body is a group of one. Every body, alone or in a ``ParticleGroup``, is a row of a body
table from the moment it is made: a table of its own (or its group's) until it enters a
model, then the world's (``Table.move``). So the handle reads and writes one store, with
one set of rules (``write_bodies``), before and after.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from zora.core.component import Component, _readonly
from zora.core.errors import StaleHandleError
from zora.core.group import Group
from zora.core.properties import Property
from zora.physics.rotation import box_inertia, momentum_from_omega, omega_from_momentum
from zora.physics.table import RowHandles, Table
from zora.physics.world import FIXED, ROTATES, World, body_table, set_mass

_MIN_MASS = 1e-9


class Body(Component):
    """Base of everything with a position: a handle (table, id) over one body row.

    The row is in a table of the body's own until the body is added to a model, then in
    the world's, so the engine and the handle see the same numbers.
    """

    position = Property("vec3", (0.0, 0.0, 0.0), unit="m", field="pos", doc="centre position")
    velocity = Property("vec3", (0.0, 0.0, 0.0), unit="m/s", field="vel", doc="velocity")
    mass = Property("float", 1.0, unit="kg", min=_MIN_MASS, field="mass", doc="mass")
    fixed = Property("bool", False, field="flags", doc="held in place: forces do not move it")
    radius = Property("float", 0.0, unit="m", min=0.0, field="radius",
                      doc="nominal size, for relations that scale with it (repellers)")
    pressure = Property("float", 0.0, unit="N", readonly=True, saved=False, field="pressure",
                        doc="sum of the pushing forces on the body in the last step")

    _rotates = False
    _attach_phase = 0

    def __init__(self, name: str | None = None, **props: Any) -> None:
        self._world: World | None = None
        self._table: Table = body_table("body", capacity=1)
        self._id = int(self._table.add(1, flags=ROTATES if self._rotates else 0)[0])
        super().__init__(name)
        for prop in self._props.values():  # the defaults, by the same rules as any value
            if prop.field is not None and prop.default is not None and prop.name not in props:
                self._write(prop.field, 0, prop.validate(prop.default, type(self).__name__))
        self.set_properties(**props)

    @classmethod
    def _handle(cls, world: World, id_: int, parent: Group, name: str) -> Body:
        """A handle to an existing row (the members of bulk groups)."""
        handle = cls.__new__(cls)
        handle._world = world
        handle._table = world.bodies
        handle._id = int(id_)
        Component.__init__(handle, name)
        handle._parent = parent
        handle._model = parent._model
        return handle

    @property
    def id(self) -> int:
        """The body's id in its model's world (stable while it lives; -1 before it is added)."""
        return self._id if self._world is not None else -1

    def _row(self) -> int:
        try:
            return self._table.row(self._id)
        except KeyError:
            raise StaleHandleError(f"{self.label} was removed from its model") from None

    def _prop_get(self, prop: Property) -> Any:
        if prop.field is None:
            return super()._prop_get(prop)
        return _readonly(self._read(prop.field, self._row()))

    def _prop_set(self, prop: Property, value: Any) -> None:
        if prop.field is None:
            super()._prop_set(prop, value)
            if prop.name == "size":  # the inertia follows
                self._write("mass", self._row(), self._read("mass", self._row()))
            return
        self._write(prop.field, self._row(), value)

    def _read(self, field: str, row: int) -> Any:
        b = self._table
        if field == "flags":
            return bool(b.col("flags")[row] & FIXED)
        if field == "angmom":
            return omega_from_momentum(b.col("q")[row], b.col("inv_inertia")[row],
                                       b.col("angmom")[row])
        if field == "angmom_raw":
            return b.col("angmom")[row].copy()
        value = b.col(field)[row]
        return float(value) if value.ndim == 0 else value.copy()

    def _write(self, field: str, row: int, value: Any) -> None:
        b = self._table
        if field == "angmom":
            b.col("angmom")[row] = momentum_from_omega(b.col("q")[row], b.col("inertia")[row],
                                                       np.asarray(value, dtype=np.float64))
        elif field == "angmom_raw":
            b.col("angmom")[row] = value
        else:
            write_bodies(b, np.array([row]), field, value,
                         self.unit_inertia() if self._rotates else None)

    def unit_inertia(self) -> np.ndarray:
        """Principal moments of inertia per kilogram (m^2), in the body frame."""
        return np.zeros(3)

    def _attach(self, model: Any) -> None:
        super()._attach(model)
        world: World = model.world
        self._id = int(self._table.move(np.array([self._id]), world.bodies,
                                        owner=self._uid)[0])
        self._table = world.bodies
        self._world = world
        world.owners[self._uid] = self

    def _detach(self) -> None:
        world = self._world
        if world is not None and world.bodies.alive(np.array([self._id]))[0]:
            world.remove_bodies(np.array([self._id]))
            world.owners.pop(self._uid, None)
        super()._detach()

    def describe_body(self, body_id: int) -> str:
        """How messages name this body."""
        return self.label

    def _owned_ids(self) -> np.ndarray:
        """Ids of the rows this component owns, in its own order."""
        return np.array([self._id], dtype=np.int64)

    def body_ids(self) -> np.ndarray:
        """The ids of the bodies this component stands for (itself)."""
        if self._world is None:
            raise ValueError(f"{self.label} is not in a model yet; add it before relating it")
        self._row()
        return np.array([self._id], dtype=np.int64)


def write_bodies(bodies: Table, rows: np.ndarray, field: str, value: Any,
                 unit_inertia: np.ndarray | None = None) -> None:
    """Set column ``field`` of body ``rows`` by the engine's rules, for a body and a group
    alike: ``flags`` is whether each is fixed (a fixed body stops), ``mass`` sets the
    inertia too (``unit_inertia``, for rotating bodies) and the inverses follow."""
    if field == "flags":
        fixed = np.broadcast_to(np.asarray(value, dtype=bool), rows.shape)
        flags = bodies.col("flags")
        flags[rows] = np.where(fixed, flags[rows] | FIXED, flags[rows] & ~FIXED)
        bodies.col("vel")[rows[fixed]] = 0.0
        bodies.col("angmom")[rows[fixed]] = 0.0
    elif field == "mass":
        set_mass(bodies, rows, value, unit_inertia)
    else:
        bodies.col(field)[rows] = value


class Particle(Body, type_name="zora.Particle"):
    """A point mass: position (m), velocity (m/s), mass (kg), no extent, no rotation."""

    def __init__(self, position: Any = (0.0, 0.0, 0.0), velocity: Any = 0.0, mass: float = 1.0,
                 fixed: bool = False, name: str | None = None, **props: Any) -> None:
        super().__init__(name, position=position, velocity=velocity, mass=mass, fixed=fixed,
                         **props)


class RigidBody(Body):
    """A body with extent and orientation; forces off its centre make it turn."""

    orientation = Property("quat", (1.0, 0.0, 0.0, 0.0), field="q",
                           doc="rotation from body to world frame, unit quaternion (w, x, y, z)")
    angular_velocity = Property("vec3", (0.0, 0.0, 0.0), unit="rad/s", field="angmom",
                                saved=False, doc="angular velocity in the world frame")
    angular_momentum = Property("vec3", None, unit="kg m^2/s", field="angmom_raw",
                                doc="angular momentum in the world frame (the saved state)")
    size = Property("vec3", (1.0, 1.0, 1.0), unit="m", min=0.0, doc="edge lengths x, y, z")

    _rotates = True

    def __init__(self, position: Any = (0.0, 0.0, 0.0), size: Any = (1.0, 1.0, 1.0),
                 orientation: Any = (1.0, 0.0, 0.0, 0.0), velocity: Any = 0.0,
                 angular_velocity: Any = 0.0, mass: float = 1.0, fixed: bool = False,
                 name: str | None = None, **props: Any) -> None:
        # size and mass, then orientation, before the angular velocity they turn into momentum
        super().__init__(name, size=size, mass=mass, position=position,
                         orientation=orientation, velocity=velocity,
                         angular_velocity=angular_velocity, fixed=fixed, **props)

    def unit_inertia(self) -> np.ndarray:
        inertia = box_inertia(1.0, self._values["size"])
        return np.maximum(inertia, 1e-12)

    def to_world(self, local: Any) -> np.ndarray:
        """A point given in the body frame (m), in world coordinates (m)."""
        from zora.physics.rotation import rotate

        return self.position + rotate(np.asarray(self.orientation), np.asarray(local, float))

    @property
    def normal(self) -> np.ndarray:
        """The body's local z axis in the world frame (a plane's normal)."""
        from zora.physics.rotation import rotate

        return rotate(np.asarray(self.orientation), np.array([0.0, 0.0, 1.0]))


class Block(RigidBody, type_name="zora.Block"):
    """A solid cuboid of ``size`` (m) and ``mass`` (kg) with uniform density."""


class Plane(RigidBody, type_name="zora.Plane"):
    """A thin rectangular plate of ``size`` (x, y in m; z is ignored) in its local xy plane.

    Its ``normal`` is the local z axis. Fixed planes are the usual floors and walls.
    """

    def unit_inertia(self) -> np.ndarray:
        sx, sy, _ = self._values["size"]
        return np.maximum(box_inertia(1.0, np.array([sx, sy, 0.0])), 1e-12)


class ParticleGroup(RowHandles, Group, type_name="zora.ParticleGroup"):
    """Many particles created in one call and kept as arrays.

    ``group[i]`` gives a ``Particle`` handle to row ``i`` (created on first access);
    ``group.positions`` is an (N, 3) array (m). Relations whose target is the group apply
    to every particle in it.

    Every member also has a ``key``: an integer that grows with each particle appended and
    never changes while the particle lives, so keys are always in member order. Use keys,
    not indices (which shift when members are removed), to name members in your own data
    structures. Keys are not saved: a loaded group numbers its members 0..N-1, which keeps
    their order, and so every decision that sorts by key.
    """

    positions = Property("array", shape=(None, 3), unit="m", field="pos",
                         doc="the particles' positions")
    velocities = Property("array", shape=(None, 3), unit="m/s", field="vel",
                          doc="the particles' velocities")
    masses = Property("array", shape=(None,), unit="kg", min=_MIN_MASS, field="mass",
                      doc="the particles' masses")
    fixed = Property("array", dtype="bool", shape=(None,), field="flags",
                     doc="which particles are held in place")

    def __init__(self, name: str | None = None, positions: Any = None, velocities: Any = None,
                 masses: Any = 1.0, fixed: Any = False, **props: Any) -> None:
        super().__init__(name, **props)
        self._world: World | None = None
        self._table: Table = body_table("particles", capacity=1)  # the world's once added
        self._ids = np.zeros(0, dtype=np.int64)
        self._keys = np.zeros(0, dtype=np.int64)  # ascending, parallel to _ids
        self._next_key = 0
        self._handles: dict[int, Particle] = {}
        self._create(self._arrays(positions if positions is not None else np.zeros((0, 3)),
                                  velocities, masses, fixed))

    def _arrays(self, positions: Any, velocities: Any, masses: Any,
                fixed: Any) -> dict[str, np.ndarray]:
        """Validated columns for new particles, by world column."""
        props = self._props
        pos = props["positions"].validate(positions, self)
        if pos.ndim == 1:
            pos = pos.reshape(1, 3)
        n = len(pos)
        given = {"vel": 0.0 if velocities is None else velocities, "mass": masses,
                 "flags": fixed}
        out = {"pos": pos}
        for name in ("velocities", "masses", "fixed"):
            prop = props[name]
            out[prop.field] = prop.fit(prop.validate(given[prop.field], self), n, self)
        return out

    # -- rows ---------------------------------------------------------------------------------

    def _attach(self, model: Any) -> None:
        Component._attach(self, model)
        world = model.world
        self._ids = self._table.move(self._ids, world.bodies, owner=self._uid)
        self._table = world.bodies
        self._world = world
        world.owners[self._uid] = self

    def _create(self, arrays: dict[str, np.ndarray]) -> np.ndarray:
        b = self._table
        ids = b.add(len(arrays["pos"]), owner=-1 if self._world is None else self._uid)
        rows = b.rows(ids)
        b.col("pos")[rows] = arrays["pos"]
        b.col("vel")[rows] = arrays["vel"]
        write_bodies(b, rows, "mass", arrays["mass"])
        b.col("flags")[rows] = np.where(arrays["flags"], FIXED, 0).astype(np.uint8)
        self._ids = np.concatenate([self._ids, ids])
        self._keys = np.concatenate([self._keys, np.arange(self._next_key,
                                                           self._next_key + len(ids))])
        self._next_key += len(ids)
        return ids

    def _detach(self) -> None:
        world = self._world
        if world is not None and self._ids.size:
            live = self._ids[world.bodies.alive(self._ids)]
            world.remove_bodies(live)
            world.owners.pop(self._uid, None)
        self._ids = np.zeros(0, dtype=np.int64)
        self._keys = np.zeros(0, dtype=np.int64)
        super()._detach()

    def _rows(self) -> np.ndarray:
        return self._table.rows(self._ids)

    def append(self, positions: Any, velocities: Any = None, masses: Any = 1.0,
               fixed: Any = False) -> np.ndarray:
        """Add particles at run time; returns their indices in the group."""
        start = len(self)
        ids = self._create(self._arrays(positions, velocities, masses, fixed))
        if self._world is not None:
            self._changed()
        return np.arange(start, start + len(ids))

    def remove_rows(self, indices: Any) -> None:
        """Remove particles by index; relations attached to them go with them."""
        idx = np.unique(np.asarray(indices, dtype=np.int64))
        if idx.size and (idx.min() < 0 or idx.max() >= len(self)):
            raise IndexError(f"{self.label}: index out of range 0..{len(self) - 1}")
        ids = self._ids[idx]
        if self._world is None:
            self._table.remove(ids)
        else:
            self._world.remove_bodies(ids)
        self._forget(ids)

    def _forget(self, ids: np.ndarray) -> None:
        """Drop ``ids`` from the group (their rows are already gone)."""
        keep = ~np.isin(self._ids, ids)
        if keep.all():
            return
        self._ids = self._ids[keep]
        self._keys = self._keys[keep]
        for id_ in ids.tolist():
            self._handles.pop(id_, None)
        self._changed()

    def _owned_ids(self) -> np.ndarray:
        return self._ids

    @property
    def keys(self) -> np.ndarray:
        """(N,) the members' keys, ascending (read-only; it stays as it was when later
        edits change the group)."""
        view = self._keys.view()
        view.flags.writeable = False
        return view

    def indices_of(self, keys: Any) -> np.ndarray:
        """The current index of each member named by key (``KeyError`` if one is gone)."""
        keys = np.asarray(keys, dtype=np.int64)
        have = self._keys
        index = have.searchsorted(keys)
        if keys.size and (index.max() >= len(have) or (have[index] != keys).any()):
            raise KeyError(f"{self.label}: no member with one of the keys")
        return index

    def member_index(self, handle: Particle) -> int:
        """The index of a member's handle (``group[i]``) in the group now."""
        return self.index_of_id(handle.id)

    def index_of_id(self, body_id: int) -> int:
        """The index of the member with body id ``body_id``."""
        hit = np.flatnonzero(self._ids == body_id)
        if hit.size == 0:
            raise KeyError(f"{self.label}: body {body_id} is not a member")
        return int(hit[0])

    def describe_body(self, body_id: int) -> str:
        """How messages name the member with body id ``body_id``."""
        return f"{self.label} member {self.index_of_id(body_id)}"

    def rows_of(self, keys: Any) -> np.ndarray:
        """The body-table rows of the members named by key (for kernels over world arrays)."""
        return self._world.bodies.rows(self._ids[self.indices_of(keys)])

    def body_ids(self) -> np.ndarray:
        """The ids of the group's particles, in group order."""
        if self._world is None:
            raise ValueError(f"{self.label} is not in a model yet; add it before relating it")
        return self._ids.copy()

    # -- access -------------------------------------------------------------------------------

    def _make_handle(self, id_: int, name: str) -> Particle:
        return Particle._handle(self._world, id_, self, name)

    def __getitem__(self, index: int) -> Particle:
        """The handle of particle ``index`` (the same one every time)."""
        return super().__getitem__(index)

    def __iter__(self) -> Iterator[Particle]:
        return (self[i] for i in range(len(self)))

    @property
    def members(self) -> tuple[Component, ...]:
        return ()

    def add(self, component: Component) -> Component:
        raise TypeError(f"{self.label} holds particles as arrays; use append(positions)")

    def _prop_get(self, prop: Property) -> Any:
        if prop.kind != "array":
            return super()._prop_get(prop)
        if prop.field == "flags":
            return (self._table.col("flags")[self._rows()] & FIXED) != 0
        return self._table.col(prop.field)[self._rows()]

    def _prop_set(self, prop: Property, value: Any) -> None:
        if prop.kind != "array":
            super()._prop_set(prop, value)
            return
        write_bodies(self._table, self._rows(), prop.field, prop.fit(value, len(self), self))


def body_ids(target: Component) -> np.ndarray:
    """The ids of every body a relation target stands for (a body, or all bodies in a group)."""
    if isinstance(target, Body | ParticleGroup):
        if target.removed:
            return np.zeros(0, dtype=np.int64)
        return target.body_ids()
    if isinstance(target, Group):
        parts = [body_ids(m) for m in target.members if isinstance(m, Body | Group)]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
    raise ValueError(f"{target.label} is not a body or a group of bodies")
