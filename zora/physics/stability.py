"""The longest stable step of a model: its stiffest relation against the integrator.

An explicit integrator is stable on a spring of stiffness k between bodies of mass m_a
and m_b only while its step h is short enough for the pair's frequency
omega = sqrt(k (1/m_a + 1/m_b)): semi-implicit Euler and velocity Verlet need
omega h < 2, RK4 omega h < 2.83, and drag of rate gamma = c / m shortens that (Euler:
omega^2 h^2 + 2 gamma h < 4). Above it the motion grows every step, and a model whose
forces are bounded (a tilt limit, a clearance) does not even stop with a non-finite
value: it shakes for ever and reports the shaking as a result.

Each relation reports the stiffness it can put between two bodies, or between a body and
a fixed point, while it acts (``Relation.stiffness_pairs``, ``LocalRelation.table_stiffness``:
a spring its stiffness, a repeller its push per metre, a tilt limit its limit stiffness).
Each such pair is one mode of the model on its own, and the model's fastest mode is at
least as fast (its Rayleigh quotient), so a step longer than a pair's limit is unstable
for certain; drag counts with the least rate of the two bodies, spring damping not at
all, so the limit is never shorter than the true one. ``step_limit`` finds the shortest
over every pair, and ``Model.run`` refuses a ``dt / substeps`` above it.

The limit of each integrator is found from the amplification of its own update on the
test oscillator x'' = -omega^2 x - gamma x' (a 2 x 2 matrix per step), so a new
integrator needs only its matrix here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from zora.physics.world import FIXED, HELD, World

GROUND = -1  # the b row of a pair whose other end is a fixed point


@dataclass(frozen=True)
class Stiffness:
    """Pairs of body rows (``b`` = GROUND: tied to a fixed point) and the stiffness (N/m)
    a relation can put between them while it acts; ``owners`` the uid of the component
    each pair belongs to."""

    a: np.ndarray
    b: np.ndarray
    k: np.ndarray
    owners: np.ndarray

    @staticmethod
    def grounded(rows: np.ndarray, k: float | np.ndarray, owner: int) -> Stiffness:
        """Bodies ``rows`` each tied to a fixed point with stiffness ``k`` (N/m)."""
        rows = np.asarray(rows, dtype=np.int64)
        return Stiffness(rows, np.full(rows.size, GROUND, np.int64),
                         np.broadcast_to(np.asarray(k, np.float64), rows.shape),
                         np.full(rows.size, owner, np.int64))


@dataclass(frozen=True)
class StepLimit:
    """The longest stable step (s) and the pair that sets it."""

    seconds: float
    owner: int  # uid of the relation, -1 for the drag on one body
    a: int  # body rows; b is GROUND for a pull towards a fixed point
    b: int
    stiffness: float  # N/m
    rate: float  # omega^2 of the pair (1/s^2)
    drag_rate: float  # gamma counted (1/s)


# Amplification of one step on the test oscillator, as (trace, determinant) of the 2 x 2
# matrix taking (x, v) to (x', v'); arrays of omega^2 (l), gamma (g) and step (h).
def _euler(l: np.ndarray, g: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Semi-implicit Euler: v' = v + h a(x, v), x' = x + h v'."""
    return 2.0 - l * h * h - g * h, 1.0 - g * h


def _verlet(l: np.ndarray, g: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocity Verlet as ``integrators.velocity_verlet`` takes it (the second force at
    the half-step velocity)."""
    a1, b1 = 1.0 - 0.5 * g * h, -0.5 * l * h
    m00, m01 = 1.0 + h * b1, h * a1
    m10, m11 = a1 * b1 + b1 * m00, a1 * a1 + b1 * m01
    return m00 + m11, m00 * m11 - m01 * m10


def _rk4(l: np.ndarray, g: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Classical RK4: the matrix is the degree-4 Taylor polynomial of exp(h A)."""
    # A = [[0, 1], [-l, -g]]; powers of A by the recurrence on its two columns
    eye = np.ones_like(l)
    zero = np.zeros_like(l)
    m = [[eye, zero], [zero, eye]]
    term = [[eye, zero], [zero, eye]]
    for n in range(1, 5):
        # term = term @ (h A) / n
        t00 = term[0][1] * (-l) * h / n
        t01 = (term[0][0] - term[0][1] * g) * h / n
        t10 = term[1][1] * (-l) * h / n
        t11 = (term[1][0] - term[1][1] * g) * h / n
        term = [[t00, t01], [t10, t11]]
        m = [[m[0][0] + t00, m[0][1] + t01], [m[1][0] + t10, m[1][1] + t11]]
    return m[0][0] + m[1][1], m[0][0] * m[1][1] - m[0][1] * m[1][0]


AMPLIFICATION: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
    "semi-implicit-euler": _euler,
    "velocity-verlet": _verlet,
    "rk4": _rk4,
}


def growth(integrator: str, l: np.ndarray, g: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The spectral radius of one step: above 1 the motion grows."""
    trace, det = AMPLIFICATION[integrator](l, g, h)
    root = np.sqrt((trace * trace - 4.0 * det).astype(np.complex128))
    return np.maximum(np.abs(0.5 * (trace + root)), np.abs(0.5 * (trace - root)))


def stable_steps(integrator: str, l: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The longest stable step (s) of each test oscillator (omega^2 ``l`` in 1/s^2,
    gamma ``g`` in 1/s; inf where both are 0), by bisection to a relative 1e-9."""
    l = np.asarray(l, np.float64)
    g = np.asarray(g, np.float64)
    # no method here is stable beyond 4 / |eigenvalue|, and |eigenvalue| >= max(omega, g/2)
    scale = np.maximum(np.sqrt(l), 0.5 * g)
    out = np.full(l.shape, np.inf)
    live = scale > 0
    lo = np.zeros(np.count_nonzero(live))
    hi = 4.0 / scale[live]
    ll, gg = l[live], g[live]
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        ok = growth(integrator, ll, gg, mid) <= 1.0 + 1e-12
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    out[live] = lo
    return out


@dataclass(frozen=True)
class StepLimits:
    """Two bounds on the step (s): above ``unstable_above`` one reported pair on its own
    is unstable (a run would shake apart for certain); below ``stable_below`` every
    body stays stable with all its reported relations acting on it at once (a bound by
    Gershgorin's circles on the mass-weighted stiffness). Between the two it may go either
    way."""

    unstable_above: StepLimit | None
    stable_below: StepLimit | None


def step_limits(world: World, integrator: str) -> StepLimits:
    """Both bounds over every pair the relations report (see the module); None where
    nothing limits the step. The world must be compiled."""
    records = world.stiffness()
    a, b, owners = (np.concatenate([np.zeros(0, np.int64), *(getattr(r, key) for r in records)])
                    for key in ("a", "b", "owners"))
    k = np.concatenate([np.zeros(0), *(r.k for r in records)])
    bodies = world.bodies
    n = bodies.n
    free = (bodies.col("flags") & (FIXED | HELD)) == 0
    inv = np.where(free, bodies.col("inv_mass"), 0.0)
    rate = np.zeros(n) if world.drag.shape[0] != n else world.drag * inv
    grounded = b == GROUND
    b_safe = np.where(grounded, 0, b)
    inv_a, inv_b = inv[a], np.where(grounded, 0.0, inv[b_safe])
    l = k * (inv_a + inv_b)
    # the drag of the pair's mode: at least the smaller rate of its free ends
    g = np.where(grounded | (inv_b == 0.0), rate[a],
                 np.where(inv_a == 0.0, rate[b_safe], np.minimum(rate[a], rate[b_safe])))
    # drag alone: a body whose drag rate is too high for the step (owner -1)
    dragged = np.flatnonzero(rate > 0)
    pair = _shortest(integrator, np.concatenate([l, np.zeros(dragged.size)]),
                     np.concatenate([g, rate[dragged]]))
    unstable = None
    if pair is not None:
        i, seconds = pair
        if i < l.size:
            unstable = StepLimit(seconds, int(owners[i]), int(a[i]), int(b[i]), float(k[i]),
                                 float(l[i]), float(g[i]))
        else:
            row = int(dragged[i - l.size])
            unstable = StepLimit(seconds, -1, row, GROUND, 0.0, 0.0, float(rate[row]))
    # every relation on a body at once: sum over its pairs of k/m_i + k/sqrt(m_i m_j)
    cross = k * np.sqrt(inv_a * inv_b)
    per_a = k * inv_a + cross
    per_b = np.where(grounded, 0.0, k * inv_b + cross)
    ends = np.concatenate([a, b_safe])
    shares = np.concatenate([per_a, per_b])
    load = np.bincount(ends, weights=shares, minlength=n)
    stiff = np.bincount(ends, weights=np.concatenate([k, np.where(grounded, 0.0, k)]),
                        minlength=n)
    body = _shortest(integrator, load, rate)
    stable = None
    if body is not None:
        row, seconds = body
        mine = np.flatnonzero(ends == row)
        top = int(owners[mine[np.argmax(shares[mine])] % max(k.size, 1)]) if mine.size else -1
        stable = StepLimit(seconds, top, int(row), GROUND, float(stiff[row]),
                           float(load[row]), float(rate[row]))
    return StepLimits(unstable, stable)


def _shortest(integrator: str, l: np.ndarray, g: np.ndarray) -> tuple[int, float] | None:
    """The index of the test oscillator with the shortest stable step, and the step (s)."""
    live = np.flatnonzero((l > 0) | (g > 0))
    if live.size == 0:
        return None
    # one bisection per distinct (omega^2, gamma) pair: a complex number sorts as the pair
    pairs, first = np.unique(l[live] + 1j * g[live], return_index=True)
    steps = stable_steps(integrator, pairs.real, pairs.imag)
    worst = int(np.argmin(steps))
    return int(live[first[worst]]), float(steps[worst])
