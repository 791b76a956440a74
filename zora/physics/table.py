"""Structure-of-arrays tables with stable ids.

Rows are dense: removing rows moves rows from the end into the holes (swap-remove) and
patches the id -> row map, so ``col[:n]`` is always the live data and kernels never skip
gaps. Ids are never reused (a 64-bit counter), which is the strongest form of a
generation check: a stale id can never address another component's row, it simply maps to
no row and ``rows()`` raises.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

ColumnSpec = tuple[Any, tuple[int, ...], Any]  # dtype, per-row shape, fill value


class Table:
    """A growable set of rows with named columns and stable ids."""

    def __init__(self, name: str, columns: Mapping[str, ColumnSpec], capacity: int = 16) -> None:
        self.name = name
        self.specs = dict(columns)
        self.n = 0
        self._capacity = max(capacity, 1)
        self._data = {
            key: np.full((self._capacity, *shape), fill, dtype=dtype)
            for key, (dtype, shape, fill) in self.specs.items()
        }
        self.ids = np.zeros(self._capacity, dtype=np.int64)
        self._row_of = np.full(16, -1, dtype=np.int64)
        self._next_id = 0
        self.version = 0  # grows on every add and remove
        self.data_version = 0  # grows on every add, remove and write()

    def __len__(self) -> int:
        return self.n

    def col(self, key: str) -> np.ndarray:
        """The live rows of one column (a view; valid until the next add)."""
        return self._data[key][: self.n]

    def write(self, key: str, rows: Any, value: Any) -> None:
        """Set ``col(key)[rows] = value`` and record that the table's data changed."""
        self._data[key][: self.n][rows] = value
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
        start = self.n
        self._grow(start + count)
        new_ids = np.arange(self._next_id, self._next_id + count, dtype=np.int64)
        self._next_id += count
        if self._next_id > len(self._row_of):
            row_of = np.full(max(self._next_id, 2 * len(self._row_of)), -1, dtype=np.int64)
            row_of[: len(self._row_of)] = self._row_of
            self._row_of = row_of
        self.ids[start : start + count] = new_ids
        self._row_of[new_ids] = np.arange(start, start + count)
        for key, arr in self._data.items():
            _dtype, _shape, fill = self.specs[key]
            arr[start : start + count] = values.get(key, fill)
        self.n = start + count
        self.version += 1
        self.data_version += 1
        return new_ids

    def rows(self, ids: np.ndarray | int) -> np.ndarray:
        """Rows of live ids; ``KeyError`` if any id is not (or no longer) in the table."""
        ids_arr = np.asarray(ids, dtype=np.int64)
        if ids_arr.size and (ids_arr.min() < 0 or ids_arr.max() >= self._next_id):
            raise KeyError(f"{self.name}: unknown id")
        rows = self._row_of[ids_arr]
        if rows.size and rows.min() < 0:
            raise KeyError(f"{self.name}: id was removed")
        return rows

    def row(self, id_: int) -> int:
        """The row of one live id (``KeyError`` if it was removed)."""
        if id_ < 0 or id_ >= self._next_id or self._row_of[id_] < 0:
            raise KeyError(f"{self.name}: id {id_} was removed")
        return int(self._row_of[id_])

    def alive(self, ids: np.ndarray) -> np.ndarray:
        """Boolean mask: which of ``ids`` still have rows."""
        ids_arr = np.asarray(ids, dtype=np.int64)
        ok = (ids_arr >= 0) & (ids_arr < self._next_id)
        out = np.zeros(ids_arr.shape, dtype=bool)
        out[ok] = self._row_of[ids_arr[ok]] >= 0
        return out

    def remove(self, ids: np.ndarray | int) -> None:
        """Remove rows by id, moving rows from the end into the holes."""
        ids_arr = np.unique(np.atleast_1d(np.asarray(ids, dtype=np.int64)))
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
        self._row_of[self.ids[holes]] = holes
        self._row_of[ids_arr] = -1
        self.n = n_new
        self.version += 1
        self.data_version += 1

    def reorder(self, perm: np.ndarray) -> None:
        """Put row ``perm[k]`` at row ``k`` for every live row (ids keep their rows' data)."""
        n = self.n
        for arr in self._data.values():
            arr[:n] = arr[:n][perm]
        self.ids[:n] = self.ids[:n][perm]
        self._row_of[self.ids[:n]] = np.arange(n)
        self.version += 1
        self.data_version += 1

    def validate(self) -> None:
        """Check the internal invariants (for tests): ids and rows map one to one."""
        ids = self.ids[: self.n]
        assert len(np.unique(ids)) == self.n, f"{self.name}: duplicate ids"
        assert np.array_equal(self._row_of[ids], np.arange(self.n)), f"{self.name}: bad id map"
        assert int((self._row_of >= 0).sum()) == self.n, f"{self.name}: dangling rows"
