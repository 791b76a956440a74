"""Splits a join undid: the mesher's memory of its recent node splits (a part of the
``QuadMesher`` state, saved as node indices).

A node stretched where the mesh cannot take another node (beside an anchored chain,
whose node count holds the row at its spacing, or under a plane's pull) splits, its
quads cannot open, and the next check joins the two halves again; the node is still
stretched, so it splits again: on the built-in pavilion with edges at 80 N/m three nodes
went round that cycle 13-14 times each, every half second, to the end of the edit
window, and the mesh settled with 12 nodes without four faces where it could have 8.
A split made once the planes are on and undone by a collapse within ``split_undo_time``
marks the kept node: it is not split again. Splits made while the sphere grows (the
paper's growth, by node splits) are not remembered: a node that could not open then may
later, the sphere grown round it (remembered, the marks held that growth back: the
pavilion at 0.15 m settled with 1,816 quads and 234 nodes without four faces, CV 0.186,
against 2,281, 162 and 0.106).
"""

from __future__ import annotations

import numpy as np


class UndoneSplits:
    """The splits of the last ``split_undo_time`` seconds (node key pairs and times) and
    the nodes whose split a collapse undid (keys, in the order they were marked)."""

    def __init__(self) -> None:
        self.recent: dict[tuple[int, int], float] = {}
        self.marked: dict[int, None] = {}  # an ordered set

    def split(self, v: int, w: int, now: float) -> None:
        """Node v was split into v and w at time ``now`` (s)."""
        self.recent[(v, w)] = now

    def collapsed(self, kept: int, removed: int, now: float, horizon: float) -> None:
        """A collapse merged ``removed`` into ``kept`` at ``now`` (s): if the two were
        split within ``horizon`` seconds, the split is undone and ``kept`` is marked."""
        t = self.recent.get((kept, removed), self.recent.get((removed, kept)))
        if t is not None and now - t <= horizon + 1e-9:
            self.marked[kept] = None
        self.forget(removed)

    def forget(self, node: int) -> None:
        """Node ``node`` is gone."""
        self.marked.pop(node, None)
        for pair in [p for p in self.recent if node in p]:
            del self.recent[pair]

    def expire(self, now: float, horizon: float) -> None:
        """Drop the splits older than ``horizon`` seconds: they opened."""
        for pair in [p for p, t in self.recent.items() if now - t > horizon + 1e-9]:
            del self.recent[pair]

    def pairs(self) -> np.ndarray:
        """(N, 2) node keys of the recent splits."""
        return np.array(list(self.recent), dtype=np.int64).reshape(-1, 2)

    def times(self) -> np.ndarray:
        """(N,) times (s) of the recent splits."""
        return np.array(list(self.recent.values()), dtype=np.float64)

    def marked_nodes(self) -> np.ndarray:
        """Keys of the marked nodes."""
        return np.array(list(self.marked), dtype=np.int64)

    @classmethod
    def from_keys(cls, pairs: np.ndarray, times: np.ndarray, marked: np.ndarray) -> UndoneSplits:
        """The memory from saved node keys and times (as ``pairs``, ``times`` and
        ``marked_nodes`` give them); a ``ValueError`` if pairs and times differ in count."""
        if len(pairs) != len(times):
            raise ValueError(f"{len(pairs)} recent splits but {len(times)} split times")
        out = cls()
        for (v, w), t in zip(pairs.tolist(), times.tolist(), strict=True):
            out.recent[(int(v), int(w))] = float(t)
        out.marked = dict.fromkeys(int(x) for x in marked.tolist())
        return out
