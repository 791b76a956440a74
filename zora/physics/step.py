"""The physics of one model step, in the same phases for every integrator.

Per substep of ``dt / substeps`` seconds:

1. **forces**: the integrator calls ``World.accumulate`` (clear the accumulators, then
   every force source adds: table-backed relations one kernel per class, per-instance
   relations, linear fields) as often as its scheme needs, or lets its kernel sum the
   fused terms and fields itself;
2. **integrate**: the integrator writes the new state into the back buffers
   (``World.next_state``), never into the state;
3. **commit or roll back**: ``World.commit`` swaps the back buffers in if every value is
   finite. If not, nothing is committed and the state of before the whole step is put
   back (earlier substeps had committed theirs), and the bodies that failed are named;
4. **constrain**: relations with a hard limit (``Constraining``, e.g. a ``LineRepeller``
   with a clearance) move the bodies that crossed it back onto it, in tree order; then
   each body moved loses its speed against the move (``limits.follow_moves``), and the
   kinetic energy is measured again.
"""

from __future__ import annotations

import numpy as np

from zora.physics.integrators import Integrator
from zora.physics.world import World


def advance(world: World, integrate: Integrator, dt: float, substeps: int) -> np.ndarray:
    """Advance the world's bodies by ``dt`` seconds in ``substeps`` equal substeps.

    Returns the body rows whose new state was not finite (empty if the step is done); the
    world then holds the state from before the step. The world must be compiled.
    """
    h = dt / substeps
    before = world.snapshot() if substeps > 1 else None
    for _ in range(substeps):
        out = world.next_state()
        bad = world.commit(out, integrate(world, h, out))
        if bad.size:
            if before is not None:
                world.restore(before)
            return bad
        if world.hold_limits():  # the integrator's kinetic energy was of the velocities before
            world.last_kinetic_energy = None
    return bad
