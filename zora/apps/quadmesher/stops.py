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
back and forth as the nodes move.
"""

from __future__ import annotations

import itertools

import numpy as np

#: the weight of a side's miscount against a stop's squared distance: 0.5 (over 33 runs
#: and 27 neighbouring ones, 1 gave the same CV and slightly worse corners, 4 and 16
#: worse corners still: a stop far from its mark shears the quads round it)
COUNT_WEIGHT = 0.5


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
                 kept: list[int | None] | None = None) -> list[int]:
    """Node ids for the ``marks`` (K, 3) (m) of one line: the stops its chain runs through,
    ``ideal[i]`` (edge lengths) the length between marks i and i + 1 (round to the first
    if ``closed``). ``pos`` (N, 3) are the positions (m) of the nodes ``ids``, ``colour``
    their two colours (None: the nearest node to each mark), ``h`` the edge length (m).
    ``kept[i]``, if given, is mark i's stop before: it counts as at the mark."""
    dist = np.linalg.norm(pos[None, :, :] - marks[:, None, :], axis=2) / h  # (K, N)
    if colour is None:
        return [int(ids[k]) for k in np.argmin(dist, axis=1)]
    nearest = []  # per mark: (node index, distance) of the nearest node of each colour
    for i, row in enumerate(dist):
        pair = []
        for c in (0, 1):
            d = np.where(colour == c, row, np.inf)
            k = int(np.argmin(d))
            pair.append((k, float(d[k])))
        if kept is not None and kept[i] is not None:
            k = int(np.searchsorted(ids, kept[i]))  # ids are sorted
            pair[int(colour[k])] = (k, 0.0)
        nearest.append(pair)
    count = len(marks)
    sides = count if closed else count - 1
    # each side's weighted miscount with an even (0) and an odd (1) number of edges
    side_cost = [[COUNT_WEIGHT * miscount(float(ideal[i]), odd) for odd in (0, 1)]
                 for i in range(sides)]
    best, best_cost = None, np.inf
    # the first mark's colour only sets which colour is which: try both all the same
    for choice in itertools.product((0, 1), repeat=count):
        cost = sum(nearest[i][c][1] ** 2 for i, c in enumerate(choice))
        cost += sum(side_cost[i][choice[i] ^ choice[(i + 1) % count]] for i in range(sides))
        if cost < best_cost - 1e-12:
            best, best_cost = choice, cost
    return [int(ids[nearest[i][c][0]]) for i, c in enumerate(best)]
