"""Whether a renderer's new state would draw the picture already in the browsers.

A frame sends only what moved visibly: a settled model (or one that only creeps by less
than a hundredth of a mark) costs no messages, and a browser that renders in software
is left idle instead of repainting the same picture many times a second.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def looks_the_same(a: Any, b: Any, tol: float) -> bool:
    """Whether states ``a`` and ``b`` draw alike: arrays of one shape whose floats (m)
    differ by at most ``tol`` and whose other entries are equal, tuples and lists item by
    item, dicts key by key, anything else by ``==`` (a value without a plain truth is
    new). A NaN differs from everything."""
    if isinstance(a, (tuple, list)):
        return isinstance(b, type(a)) and len(a) == len(b) and \
            all(looks_the_same(x, y, tol) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and \
            all(looks_the_same(a[k], b[k], tol) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) or \
                a.shape != b.shape or a.dtype != b.dtype:
            return False
        if np.issubdtype(a.dtype, np.floating):
            return a.size == 0 or bool(np.max(np.abs(a - b)) <= tol)
        return bool(np.array_equal(a, b))
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # a value with no plain truth: take it as new
        return False
