"""Exports of the QuadMesher: the closed quad mesh itself, every face a quad."""

from __future__ import annotations

import os
from typing import Any

from zora.io.atomic import write_text_atomic
from zora.io.exporters import register_exporter


def is_quadmesher(model: Any) -> bool:
    return model.find("mesher") is not None and model.find("scene") is not None


def write_mesh_obj(model: Any, path: str | os.PathLike[str]) -> None:
    """The mesh as OBJ: one vertex per node, one quad face per mesh, nothing else."""
    pos, faces = model.find("mesher").mesh_geometry()
    lines = [f"# zora QuadMesher, {len(pos)} nodes, {len(faces)} quads, metres"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in pos.tolist()]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces.tolist()]
    write_text_atomic(path, "\n".join(lines) + "\n")


register_exporter("obj", write_mesh_obj, "QuadMesher: the closed quad mesh",
                  applies=is_quadmesher)
