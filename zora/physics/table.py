"""Structure-of-arrays tables with stable ids.

Rows are dense: removing rows moves rows from the end into the holes (swap-remove) and
patches the slot -> row map, so ``col[:n]`` is always the live data and kernels never skip
gaps. An id is a handle ``generation << 32 | slot`` (Box2D's scheme): a removed row's
slot is reused by a later add with the next generation, so memory is bounded by how many
rows are alive at once, and a stale id (an old generation) maps to no row: ``rows()``
raises, it never aliases the row that took its slot.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

ColumnSpec = tuple[Any, tuple[int, ...], Any]  # dtype, per-row shape, fill value
# a derived column: the column it follows and how its rows are computed from that one's
Derived = tuple[str, Callable[[np.ndarray], np.ndarray]]

SLOT_BITS = 32
SLOT_MASK = (1 << SLOT_BITS) - 1


class Table:
    """A growable set of rows with named columns and stable ids. A ``derived`` column
    (e.g. inverse mass) follows another: it is computed from that column's rows when rows
    are added and whenever that column is set through ``write``, in this one place."""

    def __init__(self, name: str, columns: Mapping[str, ColumnSpec], capacity: int = 16,
                 derived: Mapping[str, Derived] | None = None) -> None:
        self.name = name
        self.specs = dict(columns)
        self.derived = dict(derived or {})
        for key, (source, _) in self.derived.items():
            if key not in self.specs or source not in self.specs:
                raise KeyError(f"{name}: derived column {key!r} or its source {source!r} "
                               f"is not a column")
        self.n = 0
        self._capacity = max(capacity, 1)
        self._data = {
            key: np.full((self._capacity, *shape), fill, dtype=dtype)
            for key, (dtype, shape, fill) in self.specs.items()
        }
        self.ids = np.zeros(self._capacity, dtype=np.int64)
        self._row_of = np.full(16, -1, dtype=np.int64)  # per slot: its row, -1 if free
        self._gen = np.zeros(16, dtype=np.int64)  # per slot: the generation of its id
        self._slots = 0  # slots ever used (the high-water mark of live rows)
        self._free = np.zeros(0, dtype=np.int64)  # free slots, reused oldest first
        self.version = 0  # grows on every add and remove
        self.data_version = 0  # grows on every add, remove and write()

    def __len__(self) -> int:
        return self.n

    def col(self, key: str) -> np.ndarray:
        """The live rows of one column (a view; valid until the next add)."""
        return self._data[key][: self.n]

    def write(self, key: str, rows: Any, value: Any) -> None:
        """Set ``col(key)[rows] = value``, bring the columns derived from it up to date and
        record that the table's data changed (a derived column is not written directly)."""
        if key in self.derived:
            raise KeyError(f"{self.name}.{key} is derived from {self.derived[key][0]!r}")
        live = slice(0, self.n)
        self._data[key][live][rows] = value
        for target, (source, compute) in self.derived.items():
            if source == key:
                self._data[target][live][rows] = compute(self._data[key][live][rows])
        self.data_version += 1

    def raw(self, key: str) -> np.ndarray:
        """The whole buffer of one column, capacity rows (for swapping double buffers)."""
        return self._data[key]

    def set_raw(self, key: str, array: np.ndarray) -> None:
        if array.shape != self._data[key].shape:
            raise ValueError(f"{self.name}.{key}: buffer shape {array.shape} does not match")
        self._data[key] = array

    @property
    def capacity(self) -> int:
        return self._capacity

    def _grow(self, need: int) -> None:
        if need <= self._capacity:
            return
        cap = max(need, 2 * self._capacity)
        for key, arr in self._data.items():
            dtype, shape, fill = self.specs[key]
            new = np.full((cap, *shape), fill, dtype=dtype)
            new[: self.n] = arr[: self.n]
            self._data[key] = new
        ids = np.zeros(cap, dtype=np.int64)
        ids[: self.n] = self.ids[: self.n]
        self.ids = ids
        self._capacity = cap

    def add(self, count: int, **values: Any) -> np.ndarray:
        """Append ``count`` rows; ``values`` fill columns (broadcast); returns the new ids."""
        if count < 0:
            raise ValueError("count must not be negative")
        for key in values:
            if key not in self._data:
                raise KeyError(f"{self.name} has no column {key!r}")
            if key in self.derived:
                raise KeyError(f"{self.name}.{key} is derived from {self.derived[key][0]!r}")
        start = self.n
        self._grow(start + count)
        slots = self._take_slots(count)
        new_ids = (self._gen[slots] << SLOT_BITS) | slots
        self.ids[start : start + count] = new_ids
        self._row_of[slots] = np.arange(start, start + count)
        for key, arr in self._data.items():
            _dtype, _shape, fill = self.specs[key]
            arr[start : start + count] = values.get(key, fill)
        new = slice(start, start + count)
        for target, (source, compute) in self.derived.items():
            self._data[target][new] = compute(self._data[source][new])
        self.n = start + count
        self.version += 1
        self.data_version += 1
        return new_ids

    def move(self, ids: np.ndarray, into: Table, **values: Any) -> np.ndarray:
        """Move rows ``ids`` (in that order) into table ``into``, which has the same columns
        (or more); ``values`` fill or override columns there. Returns their new ids. A
        component keeps its rows in a table of its own until it enters a model, then moves
        them into the world's: one store before and after."""
        rows = self.rows(ids)
        moved = {key: self._data[key][: self.n][rows] for key in self.specs
                 if key not in self.derived and key not in values and key in into.specs}
        new = into.add(len(rows), **moved, **values)
        self.remove(ids)
        return new

    def _take_slots(self, count: int) -> np.ndarray:
        """``count`` slots: free ones first (in the order they were freed), then new ones."""
        reused = self._free[:count]
        self._free = self._free[count:]
        fresh = count - reused.size
        if self._slots + fresh > SLOT_MASK:
            raise OverflowError(f"{self.name}: more than {SLOT_MASK} rows alive")
        if self._slots + fresh > len(self._row_of):
            size = max(self._slots + fresh, 2 * len(self._row_of))
            for key in ("_row_of", "_gen"):
                old = getattr(self, key)
                new = np.full(size, -1 if key == "_row_of" else 0, dtype=np.int64)
                new[: len(old)] = old
                setattr(self, key, new)
        new = np.arange(self._slots, self._slots + fresh, dtype=np.int64)
        self._slots += fresh
        return np.concatenate([reused, new]) if reused.size else new

    def _slot_rows(self, ids: np.ndarray) -> np.ndarray:
        """The row of each id, -1 where the id is not (or no longer) alive."""
        slots = ids & SLOT_MASK
        if ids.size and (ids.min() < 0 or slots.max() >= self._slots):  # rare: foreign ids
            out = np.full(ids.shape, -1, dtype=np.int64)
            ok = (ids >= 0) & (slots < self._slots)
            ok[ok] = self._gen[slots[ok]] == (ids[ok] >> SLOT_BITS)
            out[ok] = self._row_of[slots[ok]]
            return out
        rows = self._row_of[slots]  # a new array: fancy indexing copies
        stale = self._gen[slots] != (ids >> SLOT_BITS)
        if stale.any():
            rows[stale] = -1
        return rows

    def rows(self, ids: np.ndarray | int) -> np.ndarray:
        """Rows of live ids; ``KeyError`` if any id is not (or no longer) in the table."""
        rows = self._slot_rows(np.asarray(ids, dtype=np.int64))
        if rows.size and rows.min() < 0:
            raise KeyError(f"{self.name}: id was removed or never added")
        return rows

    def row(self, id_: int) -> int:
        """The row of one live id (``KeyError`` if it was removed)."""
        slot = id_ & SLOT_MASK
        if (id_ < 0 or slot >= self._slots or self._gen[slot] != id_ >> SLOT_BITS
                or self._row_of[slot] < 0):
            raise KeyError(f"{self.name}: id {id_} was removed")
        return int(self._row_of[slot])

    def alive(self, ids: np.ndarray) -> np.ndarray:
        """Boolean mask: which of ``ids`` still have rows."""
        return self._slot_rows(np.asarray(ids, dtype=np.int64)) >= 0

    @property
    def slots(self) -> int:
        """Slots ever used: the most rows alive at once (what the id map's memory follows)."""
        return self._slots

    def remove(self, ids: np.ndarray | int) -> None:
        """Remove rows by id, moving rows from the end into the holes."""
        ids_arr = np.atleast_1d(np.asarray(ids, dtype=np.int64))
        if ids_arr.size == 1:  # the common case (a mesh edit): no sort, no set test
            self._remove_one(int(ids_arr[0]))
            return
        ids_arr = np.unique(ids_arr)
        if ids_arr.size == 0:
            return
        rows = self.rows(ids_arr)
        k = rows.size
        n_new = self.n - k
        holes = np.sort(rows[rows < n_new])
        tail = np.arange(n_new, self.n)
        movers = tail[~np.isin(tail, rows)]
        for arr in self._data.values():
            arr[holes] = arr[movers]
        self.ids[holes] = self.ids[movers]
        self._row_of[self.ids[holes] & SLOT_MASK] = holes
        slots = ids_arr & SLOT_MASK
        self._row_of[slots] = -1
        self._gen[slots] += 1  # the removed ids are stale from now on
        self._free = np.concatenate([self._free, slots])
        self.n = n_new
        self.version += 1
        self.data_version += 1

    def _remove_one(self, id_: int) -> None:
        """``remove`` for one id: the last row moves into its hole (the same result)."""
        row = self.row(id_)
        last = self.n - 1
        if row != last:
            for arr in self._data.values():
                arr[row] = arr[last]
            moved = int(self.ids[last])
            self.ids[row] = moved
            self._row_of[moved & SLOT_MASK] = row
        slot = id_ & SLOT_MASK
        self._row_of[slot] = -1
        self._gen[slot] += 1
        self._free = np.append(self._free, slot)
        self.n = last
        self.version += 1
        self.data_version += 1

    def reorder(self, perm: np.ndarray) -> None:
        """Put row ``perm[k]`` at row ``k`` for every live row (ids keep their rows' data)."""
        n = self.n
        for arr in self._data.values():
            arr[:n] = arr[:n][perm]
        self.ids[:n] = self.ids[:n][perm]
        self._row_of[self.ids[:n] & SLOT_MASK] = np.arange(n)
        self.version += 1
        self.data_version += 1

    def validate(self) -> None:
        """Check the internal invariants (for tests): ids and rows map one to one."""
        ids = self.ids[: self.n]
        assert len(np.unique(ids)) == self.n, f"{self.name}: duplicate ids"
        slots = ids & SLOT_MASK
        assert np.array_equal(self._row_of[slots], np.arange(self.n)), f"{self.name}: bad id map"
        assert np.array_equal(self._gen[slots], ids >> SLOT_BITS), f"{self.name}: bad generation"
        assert int((self._row_of >= 0).sum()) == self.n, f"{self.name}: dangling rows"
        assert self._slots == self.n + self._free.size, f"{self.name}: lost slots"


class RowHandles:
    """``len(group)`` and ``group[i]`` for a component whose members are rows of a table
    (``_ids``, in the group's order, with ``_handles`` to keep them): the handle of a row
    is made once, by ``_make_handle``, and the same one is returned after."""

    _ids: np.ndarray
    _handles: dict[int, Any]
    _make_handle: Callable[[int, str], Any]  # the class's: a new handle of row id_, name

    def __len__(self) -> int:
        return int(self._ids.size)

    def __getitem__(self, index: int) -> Any:
        n = len(self)
        if not -n <= index < n:
            raise IndexError(f"{self.label}: index {index} out of range 0..{n - 1}")
        if self._world is None:
            raise ValueError(f"{self.label} is not in a model yet")
        id_ = int(self._ids[index])
        handle = self._handles.get(id_)
        if handle is None:
            handle = self._handles[id_] = self._make_handle(id_, f"{self.name}[{index % n}]")
        return handle
