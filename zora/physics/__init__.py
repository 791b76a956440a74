"""The physics engine: array tables, bodies, relations, kernels and integrators.

This layer knows nothing of files or screens.
"""

from zora.physics.bodies import Block, Body, Particle, ParticleGroup, Plane, RigidBody
from zora.physics.drag import ViscousDrag
from zora.physics.gravity import Gravity
from zora.physics.integrators import INTEGRATORS
from zora.physics.magnets import Magnet
from zora.physics.relations import GlobalRelation, LocalRelation, Relation
from zora.physics.springs import Spring, SpringGroup
from zora.physics.world import State, World

__all__ = [
    "INTEGRATORS",
    "Block",
    "Body",
    "GlobalRelation",
    "Gravity",
    "LocalRelation",
    "Magnet",
    "Particle",
    "ParticleGroup",
    "Plane",
    "Relation",
    "RigidBody",
    "Spring",
    "SpringGroup",
    "State",
    "ViscousDrag",
    "World",
]
