"""Time integrators: semi-implicit Euler (default), velocity Verlet, classical RK4.

Each advances the world by ``dt`` seconds and returns the number of bodies whose new state
is not finite. Translational state is integrated out of place into back buffers that are
swapped in only when the result is finite, so a diverged step leaves the last good state
in place. Fixed and held bodies keep their position and have zero velocity.

Rotation integrates world angular momentum (``dL/dt = torque``) and turns the orientation
by the exact exponential map of ``omega * dt``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit, prange

from zora.physics.numerics import HOT_MATH
from zora.physics.rotation import integrate_orientation, omega_from_momentum
from zora.physics.springs import Spring, gathered
from zora.physics.world import FIXED, HELD, World

PINNED = FIXED | HELD


@njit(cache=True, parallel=True, error_model="numpy", fastmath=HOT_MATH)
def fused_euler(pos, vel, force, use_force, mass, inv_mass, flags, accel, accel_stride, drag,
                drag_stride, indptr, entry, per_spring, dt, pos_out,
                vel_out):  # pragma: no cover
    """One semi-implicit Euler step fused with the spring gather and the linear fields.

    Per body row, in parallel: F = F_other + m a - c v + the per-spring forces listed in
    the CSR (entry s: +, entry ~s: -); v' = v + F/m dt; x' = x + v' dt, written out of
    place (neighbours read the old state). It reads as little as it can: ``F_other``
    only if ``use_force`` (then it also clears it), uniform fields as one value (stride
    0). Returns a checksum that is finite exactly when every new value is (a sum of
    x - x terms, 0 for finite x and NaN otherwise: cheaper than testing each value), and
    the kinetic energy (J).
    """
    n = pos.shape[0]
    check = 0.0
    ke = 0.0
    for i in prange(n):
        if flags[i] & PINNED:
            for d in range(3):
                pos_out[i, d] = pos[i, d]
                vel_out[i, d] = 0.0
                if use_force:
                    force[i, d] = 0.0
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
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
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
    """v_half = v + F/m dt/2; x' = x + v_half dt (out of place); clears the force."""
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
            force[i, d] = 0.0


@njit(cache=True, parallel=True)
def verlet_second(pos, vel, force, inv_mass, flags, dt):  # pragma: no cover
    """v' = v_half + F'/m dt/2 in place; clears the force; counts bad rows."""
    n = vel.shape[0]
    bad = 0
    for i in prange(n):
        ok = True
        if not flags[i] & PINNED:
            w = 0.5 * inv_mass[i] * dt
            for d in range(3):
                vel[i, d] += force[i, d] * w
        for d in range(3):
            force[i, d] = 0.0
            if not (np.isfinite(vel[i, d]) and np.isfinite(pos[i, d])):
                ok = False
        if not ok:
            bad += 1
    return bad


@njit(cache=True)
def rotate_bodies(q, angmom, torque, inv_inertia, flags, rows, kick_dt,
                  turn_dt):  # pragma: no cover
    """L += torque * kick_dt, then q turned by omega(L) * turn_dt; clears the torque."""
    bad = 0
    for k in range(rows.shape[0]):
        i = rows[k]
        if flags[i] & PINNED:
            angmom[i] = 0.0
        else:
            angmom[i] += torque[i] * kick_dt
            if turn_dt != 0.0:
                omega = omega_from_momentum(q[i], inv_inertia[i], angmom[i])
                q[i] = integrate_orientation(q[i], omega, turn_dt)
        torque[i] = 0.0
        if not (np.isfinite(angmom[i]).all() and np.isfinite(q[i]).all()):
            bad += 1
    return bad


def _spring_gather_args(world: World, pos: np.ndarray,
                        vel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(indptr, entry, per-spring forces) of the plain springs at (pos, vel); empty if none."""
    table = world.tables.get(Spring)
    plan = world.compiled.get(Spring)
    if table is None or plan is None or plan.plain.size == 0:
        return np.zeros(world.bodies.n + 1, np.int64), np.zeros(0, np.int32), np.zeros((1, 3))
    springs = plan.packed(table)
    return springs.indptr, springs.entry, springs.compute(pos, vel)


def semi_implicit_euler(world: World, dt: float) -> int:
    """Symplectic Euler: kick with the forces at the current state, then drift.

    Plain springs and linear fields are evaluated inside the integration kernel.
    """
    b = world.bodies
    state = world.state()
    world.compute_forces(state, fused=True)
    n = b.n
    pos_out, vel_out = world.back("pos")[:n], world.back("vel")[:n]
    check, ke = fused_euler(state.pos, state.vel, state.force, world.has_forces, state.mass,
                            state.inv_mass, state.flags, *world.fields(),
                            *_spring_gather_args(world, state.pos, state.vel), dt, pos_out,
                            vel_out)
    world.last_kinetic_energy = ke if world.rot_rows.size == 0 else None
    bad = 0 if np.isfinite(check) else max(1, len(_bad_rows(pos_out, vel_out)))
    if bad:
        world.bad_rows = _bad_rows(pos_out, vel_out)
        return bad
    if world.rot_rows.size:
        # the rotation kick uses the torque at the current state, as the translation does
        rows = world.rot_rows
        L_new = b.col("angmom")[rows] + state.torque[rows] * dt
        bad = _turn(world, L_new, dt)
        if bad:
            return bad
    world.swap("pos")
    world.swap("vel")
    return 0


def _bad_rows(*arrays: np.ndarray) -> np.ndarray:
    ok = np.ones(len(arrays[0]), dtype=bool)
    for arr in arrays:
        ok &= np.isfinite(arr.reshape(len(arr), -1)).all(axis=1)
    return np.flatnonzero(~ok)


def _turn(world: World, L_new: np.ndarray, dt: float) -> int:
    """Set the rotating bodies' momentum to ``L_new`` and turn them; restore if not finite."""
    b = world.bodies
    rows = world.rot_rows
    q, L = b.col("q"), b.col("angmom")
    q_old, L_old = q[rows].copy(), L[rows].copy()
    L[rows] = L_new
    torque = b.col("torque")
    torque[rows] = 0.0
    bad = rotate_bodies(q, L, torque, b.col("inv_inertia"), b.col("flags"), rows, 0.0, dt)
    if bad:
        world.bad_rows = rows[_bad_rows(q[rows], L[rows])]
        q[rows], L[rows] = q_old, L_old
    return bad


def velocity_verlet(world: World, dt: float) -> int:
    """Kick half, drift, recompute forces, kick half (second order, symplectic)."""
    world.last_kinetic_energy = None
    b = world.bodies
    n = b.n
    state = world.state()
    world.compute_forces(state)
    pos_out, vel_out = world.back("pos")[:n], world.back("vel")[:n]
    verlet_first(state.pos, state.vel, state.force, state.inv_mass, state.flags, dt, pos_out,
                 vel_out)
    rows = world.rot_rows
    if rows.size:
        q, L = b.col("q"), b.col("angmom")
        saved = q[rows].copy(), L[rows].copy()
        rotate_bodies(q, L, state.torque, b.col("inv_inertia"), b.col("flags"), rows, 0.5 * dt,
                      dt)
    state2 = world.state(pos=pos_out, vel=vel_out)
    world.compute_forces(state2)
    bad = verlet_second(pos_out, vel_out, state2.force, state2.inv_mass, state2.flags, dt)
    if rows.size:
        bad += rotate_bodies(q, L, state2.torque, b.col("inv_inertia"), b.col("flags"), rows,
                             0.5 * dt, 0.0)
        if bad:
            world.bad_rows = np.union1d(_bad_rows(pos_out, vel_out),
                                        rows[_bad_rows(q[rows], L[rows])])
            q[rows], L[rows] = saved
    elif bad:
        world.bad_rows = _bad_rows(pos_out, vel_out)
    if bad == 0:
        world.swap("pos")
        world.swap("vel")
    return bad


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


def rk4(world: World, dt: float) -> int:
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
        world.compute_forces(state)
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

    def unit(q):
        return q / np.linalg.norm(q, axis=1, keepdims=True)

    k1 = deriv(x0, v0, q0, L0)
    k2 = deriv(*(s + 0.5 * dt * k for s, k in zip((x0, v0, q0, L0), k1, strict=True)))
    k2q = k2
    k3 = deriv(*(s + 0.5 * dt * k for s, k in zip((x0, v0, q0, L0), k2q, strict=True)))
    k4 = deriv(*(s + dt * k for s, k in zip((x0, v0, q0, L0), k3, strict=True)))
    new = [s + dt / 6.0 * (a + 2 * b_ + 2 * c + d)
           for s, a, b_, c, d in zip((x0, v0, q0, L0), k1, k2, k3, k4, strict=True)]
    x1, v1, q1, L1 = new
    bad_rows = ~(np.isfinite(x1).all(1) & np.isfinite(v1).all(1) & np.isfinite(q1).all(1)
                 & np.isfinite(L1).all(1))
    bad = int(bad_rows.sum())
    world.bad_rows = np.flatnonzero(bad_rows)
    if bad == 0:
        b.col("pos")[:] = x1
        b.col("vel")[:] = v1
        if rows.size:
            b.col("q")[rows] = unit(q1[rows])
            b.col("angmom")[rows] = L1[rows]
    b.col("force")[:] = 0.0
    b.col("torque")[:] = 0.0
    return bad


INTEGRATORS: dict[str, Callable[[World, float], int]] = {
    "semi-implicit-euler": semi_implicit_euler,
    "velocity-verlet": velocity_verlet,
    "rk4": rk4,
}
