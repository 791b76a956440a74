"""Where the anchored chains start and end: stops chosen by the mesh's two colours.

A closed quad mesh of a sphere is two-coloured (``QuadMesh.colours``): every edge joins
nodes of different colours, so a chain of edges between two nodes has an odd number of
edges if their colours differ and an even one if not, whatever path it takes. A side of an
opening 1.7 edge lengths long between corner nodes of one colour gets a chain of two
edges or none at all; between nodes of different colours, of one or three. The nearest
node to each corner, whatever its colour, fixed about half of the sides' counts wrongly:
on the built-in pavilion at 0.4 m, sides 1.5-1.7 edges long were held by one edge.

``choose_stops`` picks a loop's stops (an opening's four corners) together: for every
way of colouring them, the sides' parities follow, and the loop's
cost is each side's squared miscount (edges, over the side's length in edges, weighted
by ``COUNT_WEIGHT``) plus each stop's squared distance (in edge lengths) to the nearest
node of its colour; a stop chosen before counts as at its mark, so stops do not swap
back and forth as the nodes move. A corner within ``FLOOR_REACH`` of the floor line also
pays for the rows between it and the floor's chain (``row_cost``): once both chains are
on their lines no split can change that count (``QuadMesher.floor_rows``).
"""

from __future__ import annotations

import itertools

import numpy as np

#: the weight of a side's miscount against a stop's squared distance: 0.5 (over 33 runs
#: and 27 neighbouring ones, 1 gave the same CV and slightly worse corners, 4 and 16
#: worse corners still: a stop far from its mark shears the quads round it)
COUNT_WEIGHT = 0.5


#: how near the floor line (in edge lengths) an opening's corner must be for the rows
#: between to count: one or two rows, which no split can change once both lines are
#: anchored (measured on 33 runs and 27 neighbouring ones: 3 gave the same figures)
FLOOR_REACH = 2.0


#: the cost of an opening's corner on a node of a chain chosen before, against a
#: corner's squared distance (edge lengths) from its node: such a node cannot lie on both
#: planes. No run of 60 (33 and 27 neighbouring ones) has one at the default settings;
#: with edges stiffer (75 N/m) generated-1-3 at 1.12 times its edge length did, and
#: lost a side
TAKEN_COST = 100.0


def row_cost(hops: np.ndarray, gap: np.ndarray) -> np.ndarray:
    """The squared relative miscount of ``hops`` rows (edges on the shortest way to
    the floor's chain) that span ``gap`` edge lengths: (hops - gap)^2 / hops, the sum of
    the squared relative errors of ``hops`` equal edges (one row of a gap of 1.6 costs
    0.36, two rows 0.08)."""
    return (hops - gap) ** 2 / np.maximum(hops, 1.0)


def miscount(ideal: float, odd: int) -> float:
    """The squared relative miscount of the best chain of that parity (``odd`` 1: an odd
    number of edges) for a side ``ideal`` edge lengths long: (n - ideal)^2 / ideal for
    the whole number n >= 1 of that parity nearest to it."""
    n = 2 * round((ideal - odd) / 2) + odd
    if n < 1:
        n = 1 if odd else 2
    return (n - ideal) ** 2 / max(ideal, 1.0)


def choose_stops(marks: np.ndarray, ideal: np.ndarray, closed: bool, pos: np.ndarray,
                 ids: np.ndarray, colour: np.ndarray | None, h: float,
                 kept: list[int | None] | None = None,
                 extra: np.ndarray | None = None) -> list[int]:
    """Node ids for the ``marks`` (K, 3) (m) of one line: the stops its chain runs through,
    ``ideal[i]`` (edge lengths) the length between marks i and i + 1 (round to the first
    if ``closed``). ``pos`` (N, 3) are the positions (m) of the nodes ``ids``, ``colour``
    their two colours (None: the nearest node to each mark), ``h`` the edge length (m).
    ``kept[i]``, if given, is mark i's stop before: it counts as at the mark.
    ``extra`` (K, N), if given, adds to each node's cost as mark i's stop."""
    dist = np.linalg.norm(pos[None, :, :] - marks[:, None, :], axis=2) / h  # (K, N)
    if colour is None:
        return [int(ids[k]) for k in np.argmin(dist, axis=1)]
    nearest = []  # per mark: (node index, cost) of the cheapest node of each colour
    price = dist ** 2 if extra is None else dist ** 2 + extra  # (K, N)
    if kept is not None:
        for i, stop in enumerate(kept):
            if stop is not None:
                k = int(np.searchsorted(ids, stop))  # ids are sorted
                price[i, k] -= dist[i, k] ** 2
    for row in price:
        pair = []
        for c in (0, 1):
            d = np.where(colour == c, row, np.inf)
            k = int(np.argmin(d))
            pair.append((k, float(d[k])))
        nearest.append(pair)
    count = len(marks)
    sides = count if closed else count - 1
    # each side's weighted miscount with an even (0) and an odd (1) number of edges
    side_cost = [[COUNT_WEIGHT * miscount(float(ideal[i]), odd) for odd in (0, 1)]
                 for i in range(sides)]
    best, best_cost = None, np.inf
    # the first mark's colour only sets which colour is which: try both all the same
    for choice in itertools.product((0, 1), repeat=count):
        cost = sum(nearest[i][c][1] for i, c in enumerate(choice))
        cost += sum(side_cost[i][choice[i] ^ choice[(i + 1) % count]] for i in range(sides))
        if cost < best_cost - 1e-12:
            best, best_cost = choice, cost
    return [int(ids[nearest[i][c][0]]) for i, c in enumerate(best)]
