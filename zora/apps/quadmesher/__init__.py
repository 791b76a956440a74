"""The QuadMesher: an adaptive quad mesh for a spherical pavilion (``zora run quadmesher``)."""

from zora.apps.quadmesher import exporters, frames, sheetfiles  # noqa: F401  (exporters)
from zora.apps.quadmesher.build import Scene, quadmesher
from zora.apps.quadmesher.mesher import QuadMesher
from zora.apps.quadmesher.quadshape import QuadShape

__all__ = ["QuadMesher", "QuadShape", "Scene", "quadmesher"]
