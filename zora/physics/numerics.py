"""Floating-point settings shared by the hot kernels, and reproducible array arithmetic."""

import numpy as np

# fastmath without 'nnan' / 'ninf': FMA contraction, reciprocal arithmetic and fast
# functions (about 15 % on the spring kernels), still bit-reproducible for a given build,
# and non-finite values still propagate, so the divergence guard keeps working.
HOT_MATH = {"nsz", "arcp", "contract", "afn"}


# Reproducible array arithmetic. BLAS (behind ``@``, ``np.dot`` and ``np.linalg.norm`` of a
# vector) picks its kernels for the CPU it runs on, and they sum in different orders, so a
# result fed back into a simulation would differ from one machine to the next (the
# QuadMesher's rules did: the same run gave other bits with another OpenBLAS kernel set).
# These sum elementwise products with numpy's own reduction, in the same order everywhere.

def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products over the last axis (broadcasting), the same bits on every CPU."""
    return np.multiply(a, b).sum(axis=-1)


def norm(a: np.ndarray) -> np.ndarray:
    """Euclidean lengths over the last axis, the same bits on every CPU."""
    return np.sqrt(dot(a, a))
