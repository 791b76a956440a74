"""Where the camera stands to frame a model, and the ground grid's scale (no GUI code here).

``framing(lo, hi, view, fov)`` puts the whole box ``lo``..``hi`` (m) in view from one of
the named directions; ``grid_scale(extent)`` picks a cell size of 1, 2 or 5 times a power
of ten so that the grid shows about ten cells across the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the directions the camera looks from (towards the model)
#: (up stays +z: "top" looks down from a hair south of the zenith, so orbiting still turns
#: about the vertical)
VIEWS: dict[str, tuple[float, float, float]] = {
    "perspective": (-0.45, -0.6, 0.45),
    "top": (0.0, -1e-3, 1.0),
    "front": (0.0, -1.0, 0.0),
    "side": (1.0, 0.0, 0.0),
}
UP = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Framing:
    """A camera pose: where it stands, what it looks at and which way is up (m)."""

    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    radius: float  # of the sphere around the box that was framed (m)
    centre: np.ndarray


def bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The axis-aligned box (lo, hi) of the finite points (N, 3) in metres, or None."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return None
    return pts.min(axis=0), pts.max(axis=0)


def framing(lo: np.ndarray, hi: np.ndarray, view: str = "perspective",
            fov: float = math.radians(75.0), aspect: float = 1.6,
            margin: float = 1.15, direction: np.ndarray | None = None) -> Framing:
    """The pose that shows the whole box ``lo``..``hi`` (m) from direction ``view``.

    Args:
        lo, hi: the box's corners (m).
        view: one of ``VIEWS``.
        fov: the camera's vertical field of view (radians).
        aspect: the page's width over its height (a tall page frames by its width).
        margin: the framed sphere's radius over the box's bounding sphere.
        direction: look from this direction instead of the view's (towards the model;
            a "fit" keeps the direction the user looks from).
    """
    if view not in VIEWS:
        raise ValueError(f"view {view!r}: choose one of {', '.join(VIEWS)}")
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    centre = (lo + hi) / 2
    radius = _framed_radius(lo, hi, margin)
    towards = np.array(VIEWS[view], dtype=np.float64)
    if direction is not None and np.linalg.norm(direction) > 1e-12:
        towards = np.asarray(direction, dtype=np.float64)
    direction = towards / np.linalg.norm(towards)
    # the sphere fits the narrower of the two fields of view (a wide page: the vertical)
    fov = min(max(fov, 0.1), 3.0)
    narrow = min(fov, 2 * math.atan(math.tan(fov / 2) * max(aspect, 0.1)))
    distance = radius / math.sin(narrow / 2)
    return Framing(position=centre + direction * distance, look_at=centre, up=np.array(UP),
                   radius=radius, centre=centre)


def outgrown(framed: Framing, lo: np.ndarray, hi: np.ndarray, tolerance: float = 0.1,
             margin: float = 1.15) -> bool:
    """True if the box ``lo``..``hi`` no longer sits well in what ``framed`` shows: a part
    of it reaches beyond the framed sphere, or its own framing would be under half as big
    (it shrank)."""
    centre = (np.asarray(lo) + np.asarray(hi)) / 2
    radius = float(np.linalg.norm(np.asarray(hi) - np.asarray(lo))) / 2
    reach = float(np.linalg.norm(centre - framed.centre)) + radius
    return reach > framed.radius * (1 + tolerance) or \
        _framed_radius(lo, hi, margin) < framed.radius * 0.5


def _framed_radius(lo: np.ndarray, hi: np.ndarray, margin: float) -> float:
    """The radius (m) a framing of the box ``lo``..``hi`` shows: its bounding sphere's
    (0.5 m at least), times the margin."""
    return max(float(np.linalg.norm(np.asarray(hi) - np.asarray(lo))) / 2, 0.5) * margin


def grid_scale(extent: float) -> float:
    """A cell size (m) for a model ``extent`` metres across: the smallest of 1, 2 or 5
    times a power of ten that is at least 0.7 of a tenth of the extent."""
    target = max(float(extent), 1e-3) / 10
    power = 10.0 ** math.floor(math.log10(target))
    for step in (1.0, 2.0, 5.0, 10.0):
        if step * power >= target * 0.7:
            return step * power
    return 10.0 * power


def length_text(metres: float) -> str:
    """A length for a scale bar: ``0.5 m``, ``20 m``, ``2 cm``, ``5 mm``."""
    if metres < 0.01:
        return f"{metres * 1000:g} mm"
    if metres < 0.1:
        return f"{metres * 100:g} cm"
    return f"{metres:g} m"
