"""The World: the array tables the engine steps, and the force pass over all relations.

One table holds every body (particles and rigid bodies alike; a particle is a body that
does not rotate). Each table-backed relation class has a table of its own. Relations keep
body *ids*; before a step the world compiles ids to rows once per structural change, so the
kernels index plain arrays and a step does no Python work per row.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit, prange

from zora.core.hooks import Constraining
from zora.physics.limits import follow_moves
from zora.physics.numerics import dot
from zora.physics.rotation import omegas
from zora.physics.table import Table

if TYPE_CHECKING:
    from zora.physics.relations import Relation
    from zora.physics.stability import Stiffness

FIXED = np.uint8(1)
HELD = np.uint8(2)
ROTATES = np.uint8(4)

BODY_COLUMNS = {
    "pos": (np.float64, (3,), 0.0),
    "vel": (np.float64, (3,), 0.0),
    "force": (np.float64, (3,), 0.0),
    "torque": (np.float64, (3,), 0.0),
    "mass": (np.float64, (), 1.0),
    "inv_mass": (np.float64, (), 1.0),
    "flags": (np.uint8, (), 0),
    "q": (np.float64, (4,), np.array([1.0, 0.0, 0.0, 0.0])),
    "angmom": (np.float64, (3,), 0.0),
    "inertia": (np.float64, (3,), 0.0),
    "inv_inertia": (np.float64, (3,), 0.0),
    "owner": (np.int64, (), -1),
    "radius": (np.float64, (), 0.0),  # nominal size (m) that repellers may scale with
    "pressure": (np.float64, (), 0.0),  # sum of pushing force magnitudes (N), last evaluation
}


def _inverse(values: np.ndarray) -> np.ndarray:
    """1 / values, and 0 where a value is 0 (a body that does not rotate has no inertia)."""
    out = np.zeros_like(values)
    np.divide(1.0, values, out=out, where=values != 0.0)
    return out


# columns computed from another whenever it is set (Table's derived columns)
BODY_DERIVED = {"inv_mass": ("mass", _inverse), "inv_inertia": ("inertia", _inverse)}


def body_table(name: str = "bodies", capacity: int = 64) -> Table:
    """A table of bodies: the world's, or a component's own until it enters a model."""
    return Table(name, BODY_COLUMNS, capacity=capacity, derived=BODY_DERIVED)


def set_mass(bodies: Table, rows: Any, mass: Any, unit_inertia: np.ndarray | None = None) -> None:
    """Set bodies' mass (kg) and, for rotating bodies (``unit_inertia``: principal moments
    per kilogram, m^2), their inertia; the inverses are derived columns (BODY_DERIVED)."""
    bodies.write("mass", rows, mass)
    if unit_inertia is not None:
        bodies.write("inertia", rows, unit_inertia * np.asarray(mass)[..., None])


@njit(cache=True, parallel=True)
def apply_fields(force, vel, mass, accel, accel_stride, drag, drag_stride):  # pragma: no cover
    """force += mass * accel - drag * vel, for every body (stride 0: one uniform value)."""
    for i in prange(force.shape[0]):
        ia = i * accel_stride
        c = drag[i * drag_stride]
        for d in range(3):
            force[i, d] += mass[i] * accel[ia, d] - c * vel[i, d]


def _compact(per_body: np.ndarray) -> tuple[np.ndarray, int]:
    """One row and stride 0 if every row is the same, else the array and stride 1."""
    if len(per_body) == 0 or (per_body == per_body[:1]).all():
        first = per_body[:1].copy() if len(per_body) else np.zeros((1, *per_body.shape[1:]))
        return first, 0
    return per_body, 1


@dataclass
class State:
    """The arrays a force evaluation reads (and the two it writes), indexed by body row."""

    pos: np.ndarray
    vel: np.ndarray
    q: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    mass: np.ndarray
    inv_mass: np.ndarray
    inv_inertia: np.ndarray
    flags: np.ndarray


@dataclass
class NextState:
    """Where an integrator writes the state after its step: the back buffers (body rows).

    ``q`` and ``angmom`` start as copies of the current values, so an integrator need
    only write the rows of rotating bodies."""

    pos: np.ndarray
    vel: np.ndarray
    q: np.ndarray
    angmom: np.ndarray


_NO_ROWS = np.zeros(0, dtype=np.int64)


class World:
    """Every body and relation of one model, as arrays."""

    def __init__(self) -> None:
        self.bodies = body_table()
        self.tables: dict[type, Table] = {}
        self.relations: list[Relation] = []  # every relation component, in tree order
        self.constraints: list[Relation] = []  # those with a hard limit (Constraining)
        self._following = False  # within following_moves
        self._compiled_key: tuple[int, ...] | None = None
        self._relations_version = 0
        self.compiled: dict[type, Any] = {}
        self.rot_rows = np.zeros(0, dtype=np.int64)
        self._omega = np.zeros((0, 3))
        self._back: dict[str, np.ndarray] = {}
        self.owners: dict[int, Any] = {}  # component uid -> component, for error messages
        self._fused: type | None = None  # the relation class whose terms the kernel sums
        self.accel = np.zeros((0, 3))  # per-body field acceleration (m/s^2), from fields
        self.drag = np.zeros(0)  # per-body drag coefficient (N s/m), from fields
        self._fields: tuple[np.ndarray, int, np.ndarray, int] = (np.zeros((1, 3)), 0,
                                                                 np.zeros(1), 0)
        self.has_forces = False  # whether anything adds to the force accumulator
        self.has_pushers = False  # whether any relation records pressure
        self._fields_dirty = True
        self.last_kinetic_energy: float | None = None  # set by integrators that compute it

    # -- tables -------------------------------------------------------------------------------

    def table(self, cls: type) -> Table:
        """The table of a table-backed relation class, created on first use."""
        table = self.tables.get(cls)
        if table is None:
            table = Table(cls.__name__, cls.columns)
            self.tables[cls] = table
        return table

    def add_relation(self, relation: Relation) -> None:
        self.relations.append(relation)
        self._relations_version += 1

    def remove_relation(self, relation: Relation) -> None:
        if relation in self.relations:
            self.relations.remove(relation)
            self._relations_version += 1

    def remove_bodies(self, ids: np.ndarray) -> None:
        """Remove bodies by id, and with them every relation row that names one of them."""
        ids = np.asarray(ids, dtype=np.int64)
        if ids.size == 0:
            return
        self.bodies.remove(ids)
        for table in self.tables.values():
            if not table.n:
                continue
            if ids.size == 1:  # the common case (a mesh edit): no sort
                dead = (table.col("a") == ids[0]) | (table.col("b") == ids[0])
            else:
                dead = np.isin(table.col("a"), ids) | np.isin(table.col("b"), ids)
            if not dead.any():
                continue
            dead_ids = table.ids[: table.n][dead]
            dead_owners = table.col("owner")[dead]
            for uid in np.unique(dead_owners).tolist():
                owner = self.owners.get(uid)
                mine = dead_ids[dead_owners == uid]
                if owner is not None:
                    owner._bodies_removed(table, mine)
                else:
                    table.remove(mine)

    def hold(self, ids: np.ndarray, positions: np.ndarray) -> None:
        """Hold bodies at ``positions`` (m): forces stop moving them until ``release``.

        Used for dragging; unlike ``fixed`` it is not a property and is never saved.
        """
        b = self.bodies
        rows = b.rows(np.asarray(ids, dtype=np.int64))
        b.col("flags")[rows] |= HELD
        b.col("pos")[rows] = positions
        b.col("vel")[rows] = 0.0

    def fix(self, ids: np.ndarray) -> None:
        """Fix bodies where they are now (as ``fixed = True`` does; ids no longer alive are
        ignored): they stop, and stay until unfixed."""
        b = self.bodies
        ids = np.asarray(ids, dtype=np.int64)
        rows = b.rows(ids[b.alive(ids)])
        b.col("flags")[rows] |= FIXED
        b.col("vel")[rows] = 0.0

    def release(self, ids: np.ndarray) -> None:
        """Let held bodies move again (ids no longer alive are ignored)."""
        b = self.bodies
        ids = np.asarray(ids, dtype=np.int64)
        rows = b.rows(ids[b.alive(ids)])
        b.col("flags")[rows] &= ~HELD

    def fields_changed(self) -> None:
        """A linear field's parameters changed: rebuild the field arrays before the next step."""
        self._fields_dirty = True

    def touch(self) -> None:
        """Mark derived data (rows, adjacency) for recompilation before the next step."""
        self._relations_version += 1

    # -- compilation --------------------------------------------------------------------------

    def _key(self) -> tuple[int, ...]:
        return (self.bodies.version, self._relations_version,
                *(t.version for t in self.tables.values()))

    def compile(self) -> None:
        """Refresh rows and adjacency if anything structural changed since last time."""
        for relation in self.relations:
            relation._refresh()
        key = self._key()
        if key == self._compiled_key:
            if self._fields_dirty:
                self._compile_fields()
            return
        self.relations.sort(key=lambda r: r.uid)
        for table in (self.bodies, *self.tables.values()):
            self._canonicalize(table)
        flags = self.bodies.col("flags")
        self.rot_rows = np.flatnonzero((flags & ROTATES) != 0).astype(np.int64)
        self.compiled = {}
        for cls, table in self.tables.items():
            self.compiled[cls] = cls.compile_table(self, table)
        for relation in self.relations:
            relation._compile(self)
        self._compile_fields()
        self._fused = next((cls for cls, table in self.tables.items()
                            if table.n and cls.fuses(self.compiled[cls])), None)
        self.has_forces = any(
            table.n and cls.accumulates(self.compiled[cls], fused=cls is self._fused)
            for cls, table in self.tables.items()
        ) or any(r.per_instance and not r.linear_field for r in self.relations)
        self.has_pushers = any(r.pushes for r in self.relations)
        self.constraints = [r for r in self.relations if isinstance(r, Constraining)]
        self._compiled_key = self._key()

    def _canonicalize(self, table: Table) -> None:
        """Sort rows by (owner's uid, place in the owner's own order).

        Row order decides the order in which floating-point sums are taken, so a canonical
        order that depends only on the model tree (which files preserve) makes a loaded
        model step bit for bit like the one that was saved, whatever edits preceded.
        """
        n = table.n
        if n == 0:
            return
        owner_col = table.col("owner")
        place = np.zeros(n, dtype=np.int64)
        for uid in np.unique(owner_col).tolist():
            owner = self.owners.get(uid)
            if owner is None:
                continue
            ids = owner._owned_ids()
            place[table.rows(ids)] = np.arange(len(ids))
        perm = np.lexsort((place, owner_col))
        if not np.array_equal(perm, np.arange(n)):
            table.reorder(perm)

    def _compile_fields(self) -> None:
        n = self.bodies.n
        self.accel = np.zeros((n, 3))
        self.drag = np.zeros(n)
        for relation in self.relations:
            if relation.linear_field:
                relation.contribute(self.accel, self.drag)
        self._fields = (*_compact(self.accel), *_compact(self.drag))
        self._fields_dirty = False

    def fields(self) -> tuple[np.ndarray, int, np.ndarray, int]:
        """(accel, accel_stride, drag, drag_stride): uniform fields come as one row, stride 0."""
        return self._fields

    # -- state --------------------------------------------------------------------------------

    def state(self, pos: np.ndarray | None = None, vel: np.ndarray | None = None,
              q: np.ndarray | None = None, angmom: np.ndarray | None = None,
              force: np.ndarray | None = None, torque: np.ndarray | None = None) -> State:
        """A State over the live rows; arguments replace the world's own arrays."""
        b = self.bodies
        n = b.n
        q = b.col("q") if q is None else q
        angmom = b.col("angmom") if angmom is None else angmom
        if self._omega.shape[0] < b.capacity:
            self._omega = np.zeros((b.capacity, 3))
        omega = self._omega[:n]
        if self.rot_rows.size:
            omegas(q, b.col("inv_inertia"), angmom, self.rot_rows, omega)
        return State(
            pos=b.col("pos") if pos is None else pos,
            vel=b.col("vel") if vel is None else vel,
            q=q,
            omega=omega,
            force=b.col("force") if force is None else force,
            torque=b.col("torque") if torque is None else torque,
            mass=b.col("mass"),
            inv_mass=b.col("inv_mass"),
            inv_inertia=b.col("inv_inertia"),
            flags=b.col("flags"),
        )

    def accumulate(self, state: State, fused: bool = False) -> None:
        """Clear ``state.force`` and ``state.torque``, then let every force source add to
        them: each table-backed relation class in one kernel, then the per-instance
        relations, then the linear fields.

        With ``fused=True`` the fused terms (``fused_terms``) and the linear fields are
        left out: the caller's kernel applies them in the same pass as integration; the
        force accumulator is then only cleared if something else adds to it
        (``has_forces``).
        """
        if self.has_forces or not fused:
            state.force[:] = 0.0
        if self.rot_rows.size:
            state.torque[:] = 0.0
        if self.has_pushers:
            self.bodies.col("pressure")[:] = 0.0
        for cls, table in self.tables.items():
            if table.n:
                cls.batch_forces(self, table, self.compiled[cls], state,
                                 fused=fused and cls is self._fused)
        for relation in self.relations:
            if relation.per_instance:
                relation.add_forces(self, state)
        if not fused:
            apply_fields(state.force, state.vel, state.mass, *self._fields)

    def stiffness(self) -> list[Stiffness]:
        """What each relation class's table and each per-instance relation report as the
        stiffness they can put between bodies (``physics/stability.py``); compiled world."""
        out = []
        for cls, table in self.tables.items():
            if table.n:
                found = cls.table_stiffness(self, table, self.compiled[cls])
                if found is not None:
                    out.append(found)
        for relation in self.relations:
            if relation.per_instance:
                out.extend(relation.stiffness_pairs(self))
        return out

    def fused_terms(self, pos: np.ndarray,
                    vel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(indptr, entry, terms) the integration kernel sums per body row (``csr.py``):
        the pair terms of the one relation class that offers them (``fuses``) at state
        (pos, vel); empty if none does."""
        cls = self._fused
        if cls is None:
            return np.zeros(self.bodies.n + 1, np.int64), np.zeros(0, np.int32), np.zeros((1, 3))
        return cls.fused_terms(self, self.tables[cls], self.compiled[cls], pos, vel)

    # -- commit or roll back ------------------------------------------------------------------

    def next_state(self) -> NextState:
        """The back buffers an integrator writes the new state into (see ``NextState``)."""
        n = self.bodies.n
        q, angmom = self.back("q")[:n], self.back("angmom")[:n]
        if self.rot_rows.size:
            q[:] = self.bodies.col("q")
            angmom[:] = self.bodies.col("angmom")
        return NextState(self.back("pos")[:n], self.back("vel")[:n], q, angmom)

    def commit(self, out: NextState, check: float | None) -> np.ndarray:
        """Make ``out`` the state if every value in it is finite (``check``, when given, is
        a checksum that is finite exactly when the translational values are). Returns the
        body rows that are not finite: then nothing changes."""
        bad = _NO_ROWS
        if check is None or not np.isfinite(check):
            bad = _bad_rows(out.pos, out.vel)
        rows = self.rot_rows
        if rows.size:
            bad = np.union1d(bad, rows[_bad_rows(out.q[rows], out.angmom[rows])])
        if bad.size:
            return bad
        self.swap("pos")
        self.swap("vel")
        if rows.size:
            self.swap("q")
            self.swap("angmom")
        return _NO_ROWS

    def hold_limits(self) -> bool:
        """Let every relation with a hard limit (``Constraining``) put back the bodies
        that crossed it, in tree order, and take from each body moved its speed against
        the move (``limits.follow_moves``); whether any moved."""
        if not self.constraints:
            return False
        with self.following_moves():
            moved = [relation.project(self) for relation in self.constraints]
        return any(moved)

    @contextmanager
    def following_moves(self) -> Iterator[None]:
        """Within the block, bodies may be moved onto hard limits (moved only: no body
        added or removed); at its end each body moved loses its speed against its move
        (``limits.follow_moves``). Nested blocks leave it to the outermost, which sees
        every move at once."""
        if self._following:
            yield
            return
        before = self.bodies.col("pos").copy()
        self._following = True
        try:
            yield
        finally:
            self._following = False
        follow_moves(self.bodies.col("vel"), before, self.bodies.col("pos"))

    def snapshot(self) -> dict[str, np.ndarray]:
        """A copy of the integrated state (to restore if a later substep fails)."""
        return {key: self.bodies.col(key).copy() for key in ("pos", "vel", "q", "angmom")}

    def restore(self, snapshot: dict[str, np.ndarray]) -> None:
        for key, arr in snapshot.items():
            self.bodies.col(key)[:] = arr

    def back(self, key: str) -> np.ndarray:
        """The back buffer of column ``key`` (same capacity), for out-of-place integration."""
        front = self.bodies.raw(key)
        buf = self._back.get(key)
        if buf is None or buf.shape != front.shape:
            buf = np.empty_like(front)
            self._back[key] = buf
        return buf

    def swap(self, key: str) -> None:
        """Make the back buffer of ``key`` the live column (the old one becomes the back)."""
        front = self.bodies.raw(key)
        self.bodies.set_raw(key, self._back[key])
        self._back[key] = front

    def kinetic_energy(self) -> float:
        """Total kinetic energy (J): translational plus rotational."""
        b = self.bodies
        v = b.col("vel")
        # no BLAS: the same bits anywhere; a diverging run's energy is inf, not a warning
        with np.errstate(over="ignore", invalid="ignore"):
            ke = 0.5 * float((b.col("mass") * dot(v, v)).sum())
            if self.rot_rows.size:
                st = self.state()
                r = self.rot_rows
                ke += 0.5 * float(dot(st.omega[r], b.col("angmom")[r]).sum())
        return ke

    def free_count(self) -> int:
        """How many bodies are neither fixed nor held."""
        return int(np.count_nonzero(self.bodies.col("flags") & (FIXED | HELD) == 0))

    def describe_row(self, row: int) -> str:
        """Which component a body row belongs to, for messages."""
        owner = self.owners.get(int(self.bodies.col("owner")[row]))
        if owner is None:
            return f"body row {row}"
        return owner.describe_body(int(self.bodies.ids[row]))

    def validate(self) -> None:
        """Check internal invariants (tests call this after structural edits)."""
        self.bodies.validate()
        for table in self.tables.values():
            table.validate()
            for key in ("a", "b"):
                ids = table.col(key)
                assert self.bodies.alive(ids).all(), f"{table.name}.{key} names a removed body"


def _bad_rows(*arrays: np.ndarray) -> np.ndarray:
    """Rows where any of ``arrays`` (same length) holds a value that is not finite."""
    ok = np.ones(len(arrays[0]), dtype=bool)
    for arr in arrays:
        ok &= np.isfinite(arr.reshape(len(arr), -1)).all(axis=1)
    return np.flatnonzero(~ok)
