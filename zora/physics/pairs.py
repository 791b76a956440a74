"""Geometry of a pair of anchor points on two bodies, shared by pair-relation kernels."""

from __future__ import annotations

import numpy as np
from numba import njit

from zora.physics.rotation import rotate


@njit(cache=True)
def anchored_pair(pos, vel, q, omega, rotates, i, j, anchor_a, anchor_b):  # pragma: no cover
    """For bodies ``i`` and ``j`` with body-frame anchors: the vector from anchor a to anchor
    b (m), the lever arms from each centre to its anchor (m), and the anchors' relative
    velocity v_b - v_a (m/s)."""
    ra = np.zeros(3)
    rb = np.zeros(3)
    if rotates[i]:
        ra = rotate(q[i], anchor_a)
    if rotates[j]:
        rb = rotate(q[j], anchor_b)
    d = (pos[j] + rb) - (pos[i] + ra)
    va = vel[i] + np.cross(omega[i], ra)
    vb = vel[j] + np.cross(omega[j], rb)
    return d, ra, rb, vb - va
