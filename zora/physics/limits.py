"""What a hard limit does to velocity: a body a limit moved keeps no speed into the move.

Relations with a hard limit (``Constraining``) only move positions. Once they all have,
each body that moved by ``delta`` (m) loses the part of its velocity that heads against
the move: along ``delta / |delta|`` it keeps ``max(w, 0)`` of its ``w`` (m/s); across it,
all. The move is the sum of every limit's, so a body driven back to where it came from
stops, however many limits took part (two lines meeting at a corner; a path holding the
foot of a column whose top is then held over the foot), where taking away the speed into
each limit's own normal in turn leaves a share that the next step drives into them again.
A limit never gives speed: a body moved out of a limit that grew gains none.
"""

from __future__ import annotations

import numpy as np

from zora.physics.numerics import dot


def follow_moves(vel: np.ndarray, before: np.ndarray, after: np.ndarray) -> None:
    """Take from the velocities ``vel`` (N, 3, m/s, in place) of the bodies whose positions
    a limit moved from ``before`` to ``after`` (N, 3, m) their speed against the move, as
    the module says."""
    delta = after - before
    rows = np.flatnonzero((delta != 0.0).any(axis=1))
    if not rows.size:
        return
    d = delta[rows]
    unit = d / np.sqrt(dot(d, d))[:, None]
    against = np.minimum(dot(vel[rows], unit), 0.0)
    vel[rows] -= against[:, None] * unit
