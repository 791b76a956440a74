"""Floating-point settings shared by the hot kernels."""

# fastmath without 'nnan' / 'ninf': FMA contraction, reciprocal arithmetic and fast
# functions (about 15 % on the spring kernels), still bit-reproducible for a given build,
# and non-finite values still propagate, so the divergence guard keeps working.
HOT_MATH = {"nsz", "arcp", "contract", "afn"}
