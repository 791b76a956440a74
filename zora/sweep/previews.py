"""Preview pictures of a model's state (PNG), for sweep galleries.

A component may draw itself by defining ``preview(axes)`` (matplotlib axes, metres);
otherwise every layer of the model's geometry is drawn in an oblique view.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np


def _oblique(points: np.ndarray) -> np.ndarray:
    """x, y, z (m) -> a picture plane seen from the south-west, 30 degrees above."""
    az, el = np.radians(-50.0), np.radians(30.0)
    x = points[..., 0] * np.cos(az) - points[..., 1] * np.sin(az)
    depth = points[..., 0] * np.sin(az) + points[..., 1] * np.cos(az)
    y = points[..., 2] * np.cos(el) + depth * np.sin(el)
    return np.stack([x, y], axis=-1)


def render(model: Any, path: str | os.PathLike[str], size: tuple[float, float] = (4, 3)) -> None:
    """Write a PNG picture of ``model`` to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from zora.io.geometry import extract

    fig, ax = plt.subplots(figsize=size, dpi=100)
    drawn = False
    for node in model.walk():
        draw = getattr(node, "preview", None)
        if node is not model and callable(draw):
            draw(ax)
            drawn = True
    if not drawn:
        for layer in extract(model):
            lines = layer.line_array()
            if len(lines):
                ax.add_collection(LineCollection(_oblique(lines), linewidths=0.4,
                                                 colors="#445"))
            for mesh in layer.meshes:
                segs = [mesh.vertices[[*list(f), f[0]]] for f in mesh.faces]
                ax.add_collection(LineCollection([_oblique(s) for s in segs], linewidths=0.4,
                                                 colors="#a33"))
            pts = layer.point_array()
            if len(pts):
                q = _oblique(pts)
                ax.plot(q[:, 0], q[:, 1], ".", ms=1.5, color="#223")
        ax.autoscale()
    ax.set_aspect("equal")
    ax.set_axis_off()
    fig.tight_layout(pad=0.1)
    fig.savefig(path)
    plt.close(fig)
