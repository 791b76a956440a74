"""CSV of point coordinates."""

from __future__ import annotations

import csv
import io
import os

from zora.io.atomic import write_text_atomic
from zora.io.geometry import extract
from zora.model import Model


def write_csv(model: Model, path: str | os.PathLike[str]) -> None:
    """One row per point: layer, index within the layer, x, y, z (m)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["layer", "index", "x", "y", "z"])
    for layer in extract(model):
        for i, (x, y, z) in enumerate(layer.point_array().tolist()):
            writer.writerow([layer.name, i, repr(x), repr(y), repr(z)])
    write_text_atomic(path, out.getvalue())
