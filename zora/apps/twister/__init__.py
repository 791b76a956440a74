"""The Groningen Twister: a self-organising forest of columns under a slab.

``zora run twister --until-stable --out columns.xml``; see ``build.twister`` for the
parameters and ``swarm`` for the agents' rules.
"""

from zora.apps.twister import exporters  # noqa: F401  (registers the column exporters)
from zora.apps.twister.build import Habitat, twister
from zora.apps.twister.swarm import Column, ColumnSwarm

__all__ = ["Column", "ColumnSwarm", "Habitat", "twister"]
