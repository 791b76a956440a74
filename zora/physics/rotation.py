"""Quaternion and inertia arithmetic for rigid bodies (unit quaternions w, x, y, z).

Angular state is kept as world-frame angular momentum ``L``; the angular velocity is
derived, ``omega = R diag(1/I) R^T L``. Integrating ``L`` (``dL/dt = torque``) keeps a
free body's angular momentum exactly, whatever the step size.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath=False)
def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of the unit quaternion ``q`` (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r = np.empty((3, 3))
    r[0, 0] = 1 - 2 * (y * y + z * z)
    r[0, 1] = 2 * (x * y - w * z)
    r[0, 2] = 2 * (x * z + w * y)
    r[1, 0] = 2 * (x * y + w * z)
    r[1, 1] = 1 - 2 * (x * x + z * z)
    r[1, 2] = 2 * (y * z - w * x)
    r[2, 0] = 2 * (x * z - w * y)
    r[2, 1] = 2 * (y * z + w * x)
    r[2, 2] = 1 - 2 * (x * x + y * y)
    return r


@njit(cache=True, fastmath=False)
def mat_vec(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``r v`` for a 3 x 3 matrix, summed in a fixed order (``@`` in numba calls BLAS,
    whose kernels and rounding depend on the CPU)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = r[i, 0] * v[0] + r[i, 1] * v[1] + r[i, 2] * v[2]
    return out


@njit(cache=True, fastmath=False)
def mat_t_vec(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``r^T v`` for a 3 x 3 matrix, summed in a fixed order."""
    out = np.empty(3)
    for i in range(3):
        out[i] = r[0, i] * v[0] + r[1, i] * v[1] + r[2, i] * v[2]
    return out


@njit(cache=True)
def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v`` (body frame) rotated into the world frame by ``q``."""
    return mat_vec(quat_to_matrix(q), v)


@njit(cache=True)
def omega_from_momentum(q: np.ndarray, inv_inertia: np.ndarray, L: np.ndarray) -> np.ndarray:
    """World angular velocity (rad/s) from world angular momentum and body inverse inertia."""
    r = quat_to_matrix(q)
    return mat_vec(r, mat_t_vec(r, L) * inv_inertia)


@njit(cache=True)
def momentum_from_omega(q: np.ndarray, inertia: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """World angular momentum (kg m^2/s) from world angular velocity."""
    r = quat_to_matrix(q)
    return mat_vec(r, mat_t_vec(r, omega) * inertia)


@njit(cache=True)
def integrate_orientation(q: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """``q`` turned by the rotation ``omega * dt`` (exact exponential map), normalised."""
    wx, wy, wz = omega[0] * dt, omega[1] * dt, omega[2] * dt
    angle = np.sqrt(wx * wx + wy * wy + wz * wz)
    out = np.empty(4)
    if angle < 1e-300:
        out[:] = q
        return out
    half = 0.5 * angle
    s = np.sin(half) / angle
    dw, dx, dy, dz = np.cos(half), wx * s, wy * s, wz * s
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0] = dw * w - dx * x - dy * y - dz * z
    out[1] = dw * x + dx * w + dy * z - dz * y
    out[2] = dw * y - dx * z + dy * w + dz * x
    out[3] = dw * z + dx * y - dy * x + dz * w
    n = np.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
    return out / n


@njit(cache=True)
def omegas(q: np.ndarray, inv_inertia: np.ndarray, L: np.ndarray, rows: np.ndarray,
           out: np.ndarray) -> None:
    """Fill ``out[rows]`` with the angular velocities of the rotating bodies ``rows``."""
    for k in range(rows.shape[0]):
        i = rows[k]
        out[i] = omega_from_momentum(q[i], inv_inertia[i], L[i])


def box_inertia(mass: float, size: np.ndarray) -> np.ndarray:
    """Principal moments (kg m^2) of a solid cuboid of ``size`` (m) about its centre."""
    sx, sy, sz = (float(s) for s in size)
    return mass / 12.0 * np.array([sy * sy + sz * sz, sx * sx + sz * sz, sx * sx + sy * sy])
