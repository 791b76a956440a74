"""Springs: force proportional to extension, damping along the spring on relative velocity.

Force on endpoint a (and its opposite on b), with ``u`` the unit vector from a to b::

    F_a = (stiffness * (length - rest_length) + damping * (v_b - v_a) . u) * u

Design note. Springs between particles (the vast majority, "plain" springs) take two
parallel passes: ``spring_forces`` computes each spring once into a per-spring force
array; a *gather* over a CSR adjacency then sums, for each body row, the springs that
touch it (+ for the a end, - for the b end), so threads never write the same row and no
atomics are needed. The default integrator fuses the gather with integration
(``Spring.fused_terms``). Computing each spring from both ends inside the gather instead
(no per-spring array, as taichi's examples do) was measured no faster on the 300 x 300
net here (0.84-1.03x taichi against 1.03-1.08x): the net fits the cache and the
arithmetic doubles; it also needs FMA contraction off to give the same bits. Springs
with an anchor on a rigid body go through a serial scatter kernel that also accumulates
torque.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numba import njit, prange

from zora.core.component import Component
from zora.core.properties import Property
from zora.physics.bodies import Body, ParticleGroup, body_ids
from zora.physics.csr import build_adjacency, gather_forces
from zora.physics.numerics import HOT_MATH, norm
from zora.physics.pairs import anchored_pair
from zora.physics.relations import LocalRelation, Relation
from zora.physics.stability import Stiffness
from zora.physics.table import RowHandles, Table
from zora.physics.world import ROTATES, State, World

_SPRING_COLUMNS = {
    **LocalRelation.columns,
    "stiffness": (np.float64, (), 1.0),
    "damping": (np.float64, (), 0.0),
    "rest_length": (np.float64, (), np.nan),
}

@njit(cache=True, parallel=True, error_model="numpy", fastmath=HOT_MATH)
def spring_forces(pos, vel, a, b, k, c, rest, stride, out):  # pragma: no cover
    """out[s] = force of spring s on its a end (N); parameters uniform if stride is 0."""
    for s in prange(a.shape[0]):
        i = a[s]
        j = b[s]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        dz = pos[j, 2] - pos[i, 2]
        length = np.sqrt(dx * dx + dy * dy + dz * dz)
        if length > 1e-300:
            p = s * stride
            inv = 1.0 / length
            vrel = ((vel[j, 0] - vel[i, 0]) * dx + (vel[j, 1] - vel[i, 1]) * dy
                    + (vel[j, 2] - vel[i, 2]) * dz) * inv
            mag = (k[p] * (length - rest[p]) + c[p] * vrel) * inv
            out[s, 0] = mag * dx
            out[s, 1] = mag * dy
            out[s, 2] = mag * dz
        else:
            out[s, 0] = 0.0
            out[s, 1] = 0.0
            out[s, 2] = 0.0


@njit(cache=True)
def spring_scatter(pos, vel, q, omega, force, torque, rotates, a_rows, b_rows, anchor_a,
                   anchor_b, sel, k, c, rest):  # pragma: no cover
    """Add forces and torques of anchored springs ``sel`` (serial scatter)."""
    for idx in range(sel.shape[0]):
        s = sel[idx]
        i, j = a_rows[s], b_rows[s]
        d, ra, rb, vrel_vec = anchored_pair(pos, vel, q, omega, rotates, i, j, anchor_a[s],
                                            anchor_b[s])
        length = np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        if length <= 1e-300:
            continue
        u = d / length
        mag = k[s] * (length - rest[s]) + c[s] * (vrel_vec[0] * u[0] + vrel_vec[1] * u[1]
                                                  + vrel_vec[2] * u[2])
        f = mag * u
        force[i] += f
        force[j] -= f
        torque[i] += np.cross(ra, f)
        torque[j] -= np.cross(rb, f)


@dataclass
class PlainSprings:
    """What the spring kernels need for the plain springs, in plain-list order."""

    a: np.ndarray  # int32 body rows of the a ends
    b: np.ndarray
    stiffness: np.ndarray  # one value (stride 0) or one per plain spring (stride 1)
    damping: np.ndarray
    rest_length: np.ndarray
    stride: int
    indptr: np.ndarray
    entry: np.ndarray
    forces: np.ndarray  # scratch: per-spring force on the a end (N)

    def compute(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Fill and return the per-spring forces at state (pos, vel)."""
        spring_forces(pos, vel, self.a, self.b, self.stiffness, self.damping,
                      self.rest_length, self.stride, self.forces)
        return self.forces


@dataclass
class SpringPlan:
    """Rows and adjacency of the spring table, rebuilt once per structural change."""

    a_rows: np.ndarray
    b_rows: np.ndarray
    plain: np.ndarray  # table rows of the plain springs
    anchored: np.ndarray  # table rows of the anchored ones
    indptr: np.ndarray
    entry: np.ndarray
    _packed: PlainSprings | None = field(default=None, repr=False)
    _packed_version: int = -1

    def packed(self, table: Table) -> PlainSprings:
        """The plain springs ready for the kernels; parameters refreshed when the table's
        data changed. When every plain spring has the same parameters (the usual case)
        they are passed as one value with stride 0, which saves most of the reads."""
        if self._packed is None or self._packed_version != table.data_version:
            cols = [table.col(key)[self.plain]
                    for key in ("stiffness", "damping", "rest_length")]
            uniform = all(col.size and (col == col[0]).all() for col in cols)
            params = [col[:1].copy() if uniform else col for col in cols]
            forces = (self._packed.forces if self._packed is not None
                      else np.zeros((len(self.plain), 3)))
            self._packed = PlainSprings(
                self.a_rows[self.plain].astype(np.int32),
                self.b_rows[self.plain].astype(np.int32), *params, 0 if uniform else 1,
                self.indptr, self.entry, forces)
            self._packed_version = table.data_version
        return self._packed


def plan_pairs(world: World, table: Table) -> SpringPlan:
    """Compile a pair table: rows of both ends, CSR of plain pairs, list of anchored ones."""
    bodies = world.bodies
    a_rows = bodies.rows(table.col("a"))
    b_rows = bodies.rows(table.col("b"))
    flags = bodies.col("flags")
    rot = ((flags[a_rows] & ROTATES) != 0) | ((flags[b_rows] & ROTATES) != 0)
    anchored = rot | table.col("anchor_a").any(axis=1) | table.col("anchor_b").any(axis=1)
    plain = np.flatnonzero(~anchored)
    indptr, entry = build_adjacency(bodies.n, a_rows[plain], b_rows[plain])
    return SpringPlan(a_rows, b_rows, plain, np.flatnonzero(anchored), indptr, entry)


class Spring(LocalRelation, type_name="zora.Spring"):
    """A damped spring between two bodies (or each member of a group and a body).

    ``rest_length`` left unset means the distance at the moment the spring is added.
    """

    columns: ClassVar[dict[str, Any]] = _SPRING_COLUMNS

    stiffness = Property("float", 1.0, unit="N/m", min=0.0, field="stiffness",
                         doc="force per metre of extension")
    damping = Property("float", 0.0, unit="N s/m", min=0.0, field="damping",
                       doc="force per metre per second of relative speed along the spring")
    rest_length = Property("float", None, unit="m", min=0.0, field="rest_length",
                           doc="length at which the spring exerts no force")

    def __init__(self, a: Component, b: Component, stiffness: float = 1.0, damping: float = 0.0,
                 rest_length: float | None = None, name: str | None = None,
                 **props: Any) -> None:
        super().__init__(a, b, name, stiffness=stiffness, damping=damping, **props)
        if rest_length is not None:
            self.rest_length = rest_length

    def _fill_defaults(self, rows: np.ndarray) -> None:
        _fill_rest_lengths(self._world, self._table, rows)

    @property
    def length(self) -> float:
        """Current distance between the anchor points (m), of the first pair."""
        rows = self._table.rows(self._row_ids[:1])
        pa, pb = self._endpoint_points(rows)
        return float(norm(pb[0] - pa[0]))

    @classmethod
    def compile_table(cls, world: World, table: Table) -> SpringPlan:
        return plan_pairs(world, table)

    @classmethod
    def batch_forces(cls, world: World, table: Table, plan: SpringPlan, state: State,
                     fused: bool = False) -> None:
        k, c, rest = table.col("stiffness"), table.col("damping"), table.col("rest_length")
        if not fused and plan.plain.size:
            gather_forces(*cls.fused_terms(world, table, plan, state.pos, state.vel),
                          state.force)
        if plan.anchored.size:
            rotates = (state.flags & ROTATES) != 0
            spring_scatter(state.pos, state.vel, state.q, state.omega, state.force, state.torque,
                           rotates, plan.a_rows, plan.b_rows, table.col("anchor_a"),
                           table.col("anchor_b"), plan.anchored, k, c, rest)

    @classmethod
    def fuses(cls, plan: SpringPlan) -> bool:
        return plan.plain.size > 0

    @classmethod
    def table_stiffness(cls, world: World, table: Table, plan: SpringPlan) -> Stiffness:
        """Each spring's stiffness between its two bodies."""
        return Stiffness(plan.a_rows, plan.b_rows, table.col("stiffness"), table.col("owner"))

    @classmethod
    def fused_terms(cls, world: World, table: Table, plan: SpringPlan, pos: np.ndarray,
                    vel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The plain springs' forces on their a ends, with their CSR."""
        springs = plan.packed(table)
        return springs.indptr, springs.entry, springs.compute(pos, vel)

    @classmethod
    def accumulates(cls, plan: SpringPlan, fused: bool) -> bool:
        return plan.anchored.size > 0 or (not fused and plan.plain.size > 0)

    @classmethod
    def _row_handle(cls, world: World, table: Table, row_id: int, parent: Component,
                    name: str) -> Spring:
        """A handle to one row of a bulk group (e.g. ``edges[3]``)."""
        handle = cls.__new__(cls)
        handle._row_ids = np.array([row_id], dtype=np.int64)
        handle._params = {}
        handle._stale = False
        handle._unsubscribe = []
        handle._table = table
        Component.__init__(handle, name)
        handle._world = world
        handle._parent = parent
        handle._model = parent._model
        row = table.row(row_id)
        handle._values["a"] = _body_handle(world, int(table.col("a")[row]))
        handle._values["b"] = _body_handle(world, int(table.col("b")[row]))
        return handle


def _body_handle(world: World, body_id: int) -> Body | None:
    owner = world.owners.get(int(world.bodies.col("owner")[world.bodies.row(body_id)]))
    if isinstance(owner, ParticleGroup):
        return owner[owner.index_of_id(body_id)]
    return owner


def _fill_rest_lengths(world: World, table: Table, rows: np.ndarray) -> None:
    rest = table.col("rest_length")
    unset = rows[np.isnan(rest[rows])]
    if unset.size == 0:
        return
    pos = world.bodies.col("pos")
    a_rows = world.bodies.rows(table.col("a")[unset])
    b_rows = world.bodies.rows(table.col("b")[unset])
    anchored = table.col("anchor_a")[unset].any(axis=1) | table.col("anchor_b")[unset].any(axis=1)
    table.write("rest_length", unset, np.linalg.norm(pos[b_rows] - pos[a_rows], axis=1))
    for r in unset[anchored]:  # rare: recompute the few anchored ones exactly
        owner = world.owners.get(int(table.col("owner")[r]))
        if isinstance(owner, LocalRelation):
            pa, pb = owner._endpoint_points(np.array([r]))
            table.write("rest_length", r, float(norm(pb[0] - pa[0])))


class SpringGroup(RowHandles, Relation, type_name="zora.SpringGroup"):
    """Many springs between members of ``nodes`` made in one call.

    ``pairs`` is an (M, 2) array of indices into ``nodes``. ``stiffness``, ``damping`` and
    ``rest_length`` may be scalars or length-M arrays (rest length unset: current distance).
    Setting the scalar property later sets every spring in the group.
    """

    nodes = Property("ref", None, ref_type=Component, doc="the bodies the springs join")
    stiffness = Property("float", 1.0, unit="N/m", min=0.0, doc="force per metre of extension")
    damping = Property("float", 0.0, unit="N s/m", min=0.0, doc="damping along each spring")
    rest_length = Property("float", None, unit="m", min=0.0, doc="rest length of every spring")
    pairs = Property("array", dtype="int64", shape=(None, 2), min=0, readonly=True,
                     doc="indices into nodes of each spring's ends (connect, disconnect and "
                         "set_pairs change them)")
    stiffnesses = Property("array", shape=(None,), unit="N/m", min=0.0, field="stiffness",
                           saved_as="stiffness", doc="each spring's stiffness")
    dampings = Property("array", shape=(None,), unit="N s/m", min=0.0, field="damping",
                        saved_as="damping", doc="each spring's damping")
    rest_lengths = Property("array", shape=(None,), unit="m", min=0.0, field="rest_length",
                            saved_as="rest_length", doc="each spring's rest length")

    def __init__(self, name: str | None, nodes: Component, pairs: Any,
                 stiffness: Any = 1.0, damping: Any = 0.0, rest_length: Any = None,
                 **props: Any) -> None:
        pairs_arr = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        m = len(pairs_arr)
        scalars = {}
        arrays = {}
        for key, value in (("stiffness", stiffness), ("damping", damping),
                           ("rest_length", rest_length)):
            if value is None:
                arrays[key] = np.full(m, np.nan)
            elif np.ndim(value) == 0:
                scalars[key] = float(value)
                arrays[key] = np.full(m, float(value))
            else:
                arr = np.asarray(value, dtype=np.float64)
                if arr.shape != (m,):
                    raise ValueError(f"{key}: expected {m} values, got shape {arr.shape}")
                arrays[key] = arr.copy()
        for key in ("stiffness", "damping"):
            if not np.isfinite(arrays[key]).all() or (arrays[key] < 0).any():
                raise ValueError(f"SpringGroup {name!r}: {key} must be finite and not negative")
        # the springs' rows: a table of the group's own until the group enters a model
        # (ends as the nodes' keys over a particle group, else as indices), then the
        # world's Spring table (ends as body ids)
        self._world: World | None = None
        self._table: Table = Table("springs", Spring.columns, capacity=max(len(pairs_arr), 1))
        self._ids = np.zeros(0, dtype=np.int64)
        self._handles: dict[int, Spring] = {}
        self._pairs_cache: tuple[tuple[int, int], np.ndarray, np.ndarray] | None = None
        super().__init__(name, nodes=nodes, **props, **scalars)
        # before the model, the ends of springs over a particle group are its members'
        # keys, so a member removed meanwhile takes its springs along, as it would after
        self._by_key = isinstance(nodes, ParticleGroup)
        self._unfollow = nodes.observe_members(self._nodes_changed) if self._by_key else None
        self._create(pairs_arr, arrays)

    def _nodes_changed(self, nodes: ParticleGroup) -> None:
        """Before the model: drop the springs of members that left (ends are keys)."""
        if self._world is not None:
            return
        rows = self._table.rows(self._ids)
        keys = nodes.keys
        gone = ~(np.isin(self._table.col("a")[rows], keys)
                 & np.isin(self._table.col("b")[rows], keys))
        if gone.any():
            self._table.remove(self._ids[gone])
            self._ids = self._ids[~gone]

    def _ends(self) -> tuple[np.ndarray, np.ndarray]:
        """Before the model: the springs' ends as indices into ``nodes``."""
        rows = self._table.rows(self._ids)
        a, b = self._table.col("a")[rows], self._table.col("b")[rows]
        if self._by_key:
            nodes = self._values["nodes"]
            return nodes.indices_of(a), nodes.indices_of(b)
        return a.copy(), b.copy()

    def _attach(self, model: Any) -> None:
        super()._attach(model)
        if self._unfollow is not None:
            self._unfollow()
            self._unfollow = None
        own, world_table = self._table, self._world.table(Spring)
        ends = self._node_ids(*self._ends())
        self._ids = own.move(self._ids, world_table, a=ends[0], b=ends[1], owner=self._uid)
        self._table = world_table
        _fill_rest_lengths(self._world, world_table, world_table.rows(self._ids))

    def _node_ids(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The body ids of nodes ``a`` and ``b`` (indices into ``nodes``)."""
        ids = body_ids(self._values["nodes"])
        self._check_ends(np.concatenate([a, b]), len(ids))
        return ids[a], ids[b]

    def _check_ends(self, ends: np.ndarray, count: int) -> None:
        if ends.size and (ends.min() < 0 or ends.max() >= count):
            raise ValueError(f"{self.label}: pair indices must lie in 0..{count - 1}")

    def _create(self, pairs: np.ndarray, arrays: dict[str, np.ndarray]) -> np.ndarray:
        if self._world is None:  # ends as node keys or indices until the group is in a model
            a, b, owner = pairs[:, 0], pairs[:, 1], -1
            if self._by_key:
                keys = self._values["nodes"].keys
                self._check_ends(pairs, len(keys))
                a, b = keys[a], keys[b]
        else:
            (a, b), owner = self._node_ids(pairs[:, 0], pairs[:, 1]), self._uid
        new = self._table.add(len(pairs), a=a, b=b, owner=owner, **arrays)
        if self._world is not None:
            _fill_rest_lengths(self._world, self._table, self._table.rows(new))
        self._ids = np.concatenate([self._ids, new])
        return new

    def connect(self, pairs: Any, stiffness: float | None = None, damping: float | None = None,
                rest_length: float | None = None) -> np.ndarray:
        """Add springs at run time between node indices ``pairs``; returns their indices."""
        pairs_arr = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        m = len(pairs_arr)
        arrays = {
            "stiffness": np.full(m, self.stiffness if stiffness is None else stiffness, float),
            "damping": np.full(m, self.damping if damping is None else damping, float),
            "rest_length": np.full(m, np.nan if rest_length is None and self.rest_length is None
                                   else (rest_length if rest_length is not None
                                         else self.rest_length), float),
        }
        start = len(self)
        self._create(pairs_arr, arrays)
        return np.arange(start, start + m)

    def set_pairs(self, pairs: Any, stiffness: float | None = None,
                  damping: float | None = None, rest_length: float | None = None) -> None:
        """Make the group's springs exactly ``pairs`` (node indices, (M, 2)), in that order.

        A spring whose (a, b) pair is already in the group keeps its row and parameters;
        the others are removed, and new pairs are added with the given parameters (the
        group's own where not given), so a topology edit touches only what it changed.
        """
        pairs_arr = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        n = max(len(self._values["nodes"]), int(pairs_arr.max(initial=0)) + 1)
        want = pairs_arr[:, 0] * n + pairs_arr[:, 1]  # one code per ordered pair
        if len(np.unique(want)) != len(want):
            raise ValueError(f"{self.label}: a pair is listed twice")
        if self._world is None:
            self.disconnect(np.arange(len(self)))
            self.connect(pairs_arr, stiffness, damping, rest_length)
            return
        have = self.pairs
        have_codes = have[:, 0] * n + have[:, 1]
        gone = np.flatnonzero(~np.isin(have_codes, want))
        if gone.size:
            self.disconnect(gone)
            have_codes = np.delete(have_codes, gone)
        new = ~np.isin(want, have_codes)
        if new.any():
            self.connect(pairs_arr[new], stiffness, damping, rest_length)
            have_codes = np.concatenate([have_codes, want[new]])
        order = np.argsort(have_codes)
        self._ids = self._ids[order[np.searchsorted(have_codes, want, sorter=order)]]
        self._world.touch()

    def disconnect(self, indices: Any) -> None:
        """Remove springs by index."""
        idx = np.unique(np.asarray(indices, dtype=np.int64))
        ids = self._ids[idx]
        self._table.remove(ids)
        self._ids = np.delete(self._ids, idx)
        for id_ in ids.tolist():
            self._handles.pop(id_, None)

    def _bodies_removed(self, table: Table, row_ids: np.ndarray) -> None:
        table.remove(row_ids)
        self._ids = self._ids[~np.isin(self._ids, row_ids)]

    def _owned_ids(self) -> np.ndarray:
        return self._ids

    def _detach(self) -> None:
        if self._ids.size:
            self._table.remove(self._ids[self._table.alive(self._ids)])
        self._ids = np.zeros(0, dtype=np.int64)
        super()._detach()

    def _prop_get(self, prop: Property) -> Any:
        if prop.kind != "array":
            return super()._prop_get(prop)
        if prop.name == "pairs":
            return self._pairs()
        return self._table.col(prop.field)[self._table.rows(self._ids)]

    def _prop_set(self, prop: Property, value: Any) -> None:
        if prop.kind == "array":
            if prop.name == "pairs":
                self.set_pairs(value)
                return
            value = prop.fit(value, len(self), self)
        else:
            super()._prop_set(prop, value)
            if prop.name not in ("stiffness", "damping", "rest_length") or value is None:
                return
        self._table.write(prop.field or prop.name, self._table.rows(self._ids), value)

    # -- access -------------------------------------------------------------------------------

    def member_index(self, handle: Spring) -> int:
        """The index of a spring's handle (``group[i]``) in the group now."""
        return int(np.flatnonzero(self._ids == handle._row_ids[0])[0])

    def _make_handle(self, id_: int, name: str) -> Spring:
        return Spring._row_handle(self._world, self._table, id_, self, name)

    def __getitem__(self, index: int) -> Spring:
        """The handle of spring ``index`` (the same one every time)."""
        return super().__getitem__(index)

    def _pairs(self) -> np.ndarray:
        """(M, 2) indices into ``nodes`` of each spring's endpoints."""
        if self._world is None:
            return np.stack(self._ends(), axis=1)
        # kept until the springs, the bodies or the group's order change (a view drawing
        # the springs reads them every frame; the searches cost milliseconds on big nets)
        key = (self._table.data_version, self._world.bodies.version)
        cached = self._pairs_cache
        if cached is not None and cached[0] == key and cached[1] is self._ids:
            return cached[2]
        node_ids = body_ids(self._values["nodes"])
        rows = self._table.rows(self._ids)
        order = np.argsort(node_ids)
        a = order[np.searchsorted(node_ids, self._table.col("a")[rows], sorter=order)]
        b = order[np.searchsorted(node_ids, self._table.col("b")[rows], sorter=order)]
        pairs = np.stack([a, b], axis=1)
        pairs.flags.writeable = False
        self._pairs_cache = (key, self._ids, pairs)
        return pairs

    @property
    def lengths(self) -> np.ndarray:
        """(M,) current length of each spring (m)."""
        rows = self._table.rows(self._ids)
        b = self._world.bodies
        pa = b.col("pos")[b.rows(self._table.col("a")[rows])]
        pb = b.col("pos")[b.rows(self._table.col("b")[rows])]
        return np.linalg.norm(pb - pa, axis=1)

