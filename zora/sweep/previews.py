"""Preview pictures of a model's state (PNG), for sweep galleries.

A component may draw itself by defining ``preview(axes)`` (matplotlib axes, metres);
otherwise every layer of the model's geometry is drawn in an oblique view.
"""

from __future__ import annotations

import os
from typing import Any

from zora.core.hooks import Previewable


def render(model: Any, path: str | os.PathLike[str], size: tuple[float, float] = (4, 3)) -> None:
    """Write a PNG picture of ``model`` to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from zora.io.geometry import extract, oblique

    fig, ax = plt.subplots(figsize=size, dpi=100)
    drawn = False
    for node in model.walk():
        if node is not model and isinstance(node, Previewable):
            node.preview(ax)
            drawn = True
    if not drawn:
        for layer in extract(model):
            lines = layer.line_array()
            if len(lines):
                ax.add_collection(LineCollection(oblique(lines), linewidths=0.4,
                                                 colors="#445"))
            for mesh in layer.meshes:
                segs = [mesh.vertices[[*list(f), f[0]]] for f in mesh.faces]
                ax.add_collection(LineCollection([oblique(s) for s in segs], linewidths=0.4,
                                                 colors="#a33"))
            pts = layer.point_array()
            if len(pts):
                q = oblique(pts)
                ax.plot(q[:, 0], q[:, 1], ".", ms=1.5, color="#223")
        ax.autoscale()
    ax.set_aspect("equal")
    ax.set_axis_off()
    fig.tight_layout(pad=0.1)
    fig.savefig(path)
    plt.close(fig)
