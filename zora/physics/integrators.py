"""Time integrators: semi-implicit Euler (default), velocity Verlet, classical RK4.

An integrator is the middle phase of ``physics/step.py``: given the world and ``dt`` it
evaluates the forces (``World.accumulate``) as often as its scheme needs and writes the
new state into ``out`` (the world's back buffers), never into the state itself; the step
then commits it, or keeps the old state if a value is not finite. It returns a checksum
that is finite exactly when everything it wrote is, or None to have the step check.
Fixed and held bodies keep their position and have zero velocity.

Rotation integrates world angular momentum (``dL/dt = torque``) and turns the orientation
by the exact exponential map of ``omega * dt``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numba import njit, prange

from zora.physics.csr import gathered
from zora.physics.numerics import HOT_MATH
from zora.physics.rotation import integrate_orientation, omega_from_momentum
from zora.physics.world import FIXED, HELD, NextState, World

PINNED = FIXED | HELD


class Integrator(Protocol):
    """Advance ``world`` by ``dt`` seconds into ``out``; a checksum or None (see module)."""

    def __call__(self, world: World, dt: float, out: NextState) -> float | None: ...


@njit(cache=True, parallel=True, error_model="numpy", fastmath=HOT_MATH)
def fused_euler(pos, vel, force, use_force, mass, inv_mass, flags, accel, accel_stride, drag,
                drag_stride, indptr, entry, per_spring, dt, pos_out,
                vel_out):  # pragma: no cover
    """One semi-implicit Euler step fused with the spring gather and the linear fields.

    Per body row, in parallel: F = F_other + m a - c v + the per-spring forces listed in
    the CSR (entry s: +, entry ~s: -); v' = v + F/m dt; x' = x + v' dt, written out of
    place (neighbours read the old state). It reads as little as it can: ``F_other``
    only if ``use_force``, uniform fields as one value (stride 0). Returns a checksum
    that is finite exactly when every new value is (a sum of x - x terms, 0 for finite
    x and NaN otherwise: cheaper than testing each value), and the kinetic energy (J).
    """
    n = pos.shape[0]
    check = 0.0
    ke = 0.0
    for i in prange(n):
        if flags[i] & PINNED:
            for d in range(3):
                pos_out[i, d] = pos[i, d]
                vel_out[i, d] = 0.0
            continue
        ui, vi, wi = vel[i, 0], vel[i, 1], vel[i, 2]
        m = mass[i]
        ia = i * accel_stride
        c_i = drag[i * drag_stride]
        fx = m * accel[ia, 0] - c_i * ui
        fy = m * accel[ia, 1] - c_i * vi
        fz = m * accel[ia, 2] - c_i * wi
        if use_force:
            fx += force[i, 0]
            fy += force[i, 1]
            fz += force[i, 2]
        gx, gy, gz = gathered(i, indptr, entry, per_spring)
        fx += gx
        fy += gy
        fz += gz
        w = inv_mass[i] * dt
        nu = ui + fx * w
        nv = vi + fy * w
        nw = wi + fz * w
        vel_out[i, 0] = nu
        vel_out[i, 1] = nv
        vel_out[i, 2] = nw
        nx = pos[i, 0] + nu * dt
        ny = pos[i, 1] + nv * dt
        nz = pos[i, 2] + nw * dt
        pos_out[i, 0] = nx
        pos_out[i, 1] = ny
        pos_out[i, 2] = nz
        ke += 0.5 * m * (nu * nu + nv * nv + nw * nw)
        check += (nx - nx) + (ny - ny) + (nz - nz) + (nu - nu) + (nv - nv) + (nw - nw)
    return check, ke


@njit(cache=True, parallel=True)
def verlet_first(pos, vel, force, inv_mass, flags, dt, pos_out, vel_out):  # pragma: no cover
    """v_half = v + F/m dt/2; x' = x + v_half dt (out of place)."""
    n = pos.shape[0]
    for i in prange(n):
        pinned = flags[i] & PINNED
        w = 0.5 * inv_mass[i] * dt
        for d in range(3):
            if pinned:
                vel_out[i, d] = 0.0
                pos_out[i, d] = pos[i, d]
            else:
                v = vel[i, d] + force[i, d] * w
                vel_out[i, d] = v
                pos_out[i, d] = pos[i, d] + v * dt


@njit(cache=True, parallel=True)
def verlet_second(vel, force, inv_mass, flags, dt):  # pragma: no cover
    """v' = v_half + F'/m dt/2, in place."""
    for i in prange(vel.shape[0]):
        if not flags[i] & PINNED:
            w = 0.5 * inv_mass[i] * dt
            for d in range(3):
                vel[i, d] += force[i, d] * w


@njit(cache=True)
def rotate_bodies(q, angmom, torque, inv_inertia, flags, rows, kick_dt,
                  turn_dt):  # pragma: no cover
    """L += torque * kick_dt, then q turned by omega(L) * turn_dt, in place at ``rows``."""
    for k in range(rows.shape[0]):
        i = rows[k]
        if flags[i] & PINNED:
            angmom[i] = 0.0
        else:
            angmom[i] += torque[i] * kick_dt
            if turn_dt != 0.0:
                omega = omega_from_momentum(q[i], inv_inertia[i], angmom[i])
                q[i] = integrate_orientation(q[i], omega, turn_dt)


def semi_implicit_euler(world: World, dt: float, out: NextState) -> float:
    """Symplectic Euler: kick with the forces at the current state, then drift.

    The fused terms (plain springs) and the linear fields are evaluated inside the
    integration kernel.
    """
    state = world.state()
    world.accumulate(state, fused=True)
    check, ke = fused_euler(state.pos, state.vel, state.force, world.has_forces, state.mass,
                            state.inv_mass, state.flags, *world.fields(),
                            *world.fused_terms(state.pos, state.vel), dt, out.pos, out.vel)
    world.last_kinetic_energy = ke if world.rot_rows.size == 0 else None
    if world.rot_rows.size:
        # the rotation kick uses the torque at the current state, as the translation does
        rotate_bodies(out.q, out.angmom, state.torque, state.inv_inertia, state.flags,
                      world.rot_rows, dt, dt)
    return check


def velocity_verlet(world: World, dt: float, out: NextState) -> None:
    """Kick half, drift, recompute forces, kick half (second order, symplectic)."""
    world.last_kinetic_energy = None
    state = world.state()
    world.accumulate(state)
    verlet_first(state.pos, state.vel, state.force, state.inv_mass, state.flags, dt, out.pos,
                 out.vel)
    rows = world.rot_rows
    if rows.size:
        rotate_bodies(out.q, out.angmom, state.torque, state.inv_inertia, state.flags, rows,
                      0.5 * dt, dt)
    state2 = world.state(pos=out.pos, vel=out.vel, q=out.q, angmom=out.angmom)
    world.accumulate(state2)
    verlet_second(out.vel, state2.force, state2.inv_mass, state2.flags, dt)
    if rows.size:
        rotate_bodies(out.q, out.angmom, state2.torque, state.inv_inertia, state.flags, rows,
                      0.5 * dt, 0.0)
    return None


def _quat_rate(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """dq/dt = 0.5 * (0, omega) * q for rows of quaternions and angular velocities."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    ox, oy, oz = omega[:, 0], omega[:, 1], omega[:, 2]
    return 0.5 * np.stack([
        -ox * x - oy * y - oz * z,
        ox * w + oy * z - oz * y,
        -ox * z + oy * w + oz * x,
        ox * y - oy * x + oz * w,
    ], axis=1)


def rk4(world: World, dt: float, out: NextState) -> None:
    """Classical fourth-order Runge-Kutta on positions, velocities, orientations, momenta."""
    world.last_kinetic_energy = None
    b = world.bodies
    n = b.n
    pinned = (b.col("flags") & PINNED) != 0
    inv_m = b.col("inv_mass")[:, None]
    rows = world.rot_rows
    x0, v0 = b.col("pos").copy(), b.col("vel").copy()
    q0, L0 = b.col("q").copy(), b.col("angmom").copy()
    v0[pinned] = 0.0

    def deriv(x, v, q, L):
        force = np.zeros((n, 3))
        torque = np.zeros((n, 3))
        state = world.state(pos=x, vel=v, q=q, angmom=L, force=force, torque=torque)
        world.accumulate(state)
        a = force * inv_m
        a[pinned] = 0.0
        dx = v.copy()
        dx[pinned] = 0.0
        dq = np.zeros_like(q)
        dL = np.zeros_like(L)
        if rows.size:
            dq[rows] = _quat_rate(q[rows], state.omega[rows])
            dL[rows] = np.where(pinned[rows, None], 0.0, torque[rows])
        return dx, a, dq, dL

    k1 = deriv(x0, v0, q0, L0)
    k2 = deriv(*(s + 0.5 * dt * k for s, k in zip((x0, v0, q0, L0), k1, strict=True)))
    k3 = deriv(*(s + 0.5 * dt * k for s, k in zip((x0, v0, q0, L0), k2, strict=True)))
    k4 = deriv(*(s + dt * k for s, k in zip((x0, v0, q0, L0), k3, strict=True)))
    x1, v1, q1, L1 = (s + dt / 6.0 * (a + 2 * b_ + 2 * c + d)
                      for s, a, b_, c, d in zip((x0, v0, q0, L0), k1, k2, k3, k4, strict=True))
    out.pos[:] = x1
    out.vel[:] = v1
    if rows.size:
        out.q[rows] = q1[rows] / np.linalg.norm(q1[rows], axis=1, keepdims=True)
        out.angmom[rows] = L1[rows]
    return None


INTEGRATORS: dict[str, Integrator] = {
    "semi-implicit-euler": semi_implicit_euler,
    "velocity-verlet": velocity_verlet,
    "rk4": rk4,
}
