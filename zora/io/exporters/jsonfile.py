"""JSON: the model's layers of points, lines and meshes, and its metrics."""

from __future__ import annotations

import json
import os

from zora.io.atomic import write_text_atomic
from zora.io.geometry import extract
from zora.model import Model


def write_json(model: Model, path: str | os.PathLike[str]) -> None:
    """``{"model", "units", "metrics", "layers": [{"name", "points", "lines", "meshes"}]}``."""
    data = {
        "model": model.name,
        "units": "m",
        "metrics": model.metrics(),
        "layers": [
            {
                "name": layer.name,
                "points": layer.point_array().tolist(),
                "lines": layer.line_array().tolist(),
                "meshes": [{"vertices": m.vertices.tolist(), "faces": [list(f) for f in m.faces]}
                           for m in layer.meshes],
            }
            for layer in extract(model)
        ],
    }
    write_text_atomic(path, json.dumps(data))
