"""ZORA: a toolbox for self-organising, agent-based simulations in architectural design.

The user's vocabulary lives here; everything else is an implementation module.

>>> import zora
>>> m = zora.Model(dt=1e-3)
>>> a = m.add(zora.Particle(position=(0, 0, 0), fixed=True))
>>> b = m.add(zora.Particle(position=(1.5, 0, 0)))
>>> s = m.add(zora.Spring(a, b, stiffness=50.0, rest_length=1.0))
>>> m.run(steps=10).steps
10
"""

from zora._version import __version__
from zora.core import (
    Binding,
    Change,
    Component,
    Group,
    Property,
    SimulationDiverged,
    StaleHandleError,
    UnstableStep,
    ZoraError,
    bind,
)
from zora.core.hooks import Target
from zora.core.registry import add_provider
from zora.io import FileFormatError, load, save
from zora.model import Model, RunResult
from zora.physics import (
    INTEGRATORS,
    Block,
    Body,
    GlobalRelation,
    Gravity,
    LocalRelation,
    Magnet,
    Particle,
    ParticleGroup,
    Plane,
    Relation,
    RigidBody,
    Spring,
    SpringGroup,
    State,
    ViscousDrag,
    World,
)


def _shipped_types() -> None:
    """Register the shipped applications' types the first time a file needs one."""
    from zora.apps.catalog import import_applications

    import_applications()


add_provider(_shipped_types)

__all__ = [
    "INTEGRATORS",
    "Binding",
    "Block",
    "Body",
    "Change",
    "Component",
    "FileFormatError",
    "GlobalRelation",
    "Gravity",
    "Group",
    "LocalRelation",
    "Magnet",
    "Model",
    "Particle",
    "ParticleGroup",
    "Plane",
    "Property",
    "Relation",
    "RigidBody",
    "RunResult",
    "SimulationDiverged",
    "Spring",
    "SpringGroup",
    "StaleHandleError",
    "State",
    "Target",
    "UnstableStep",
    "ViscousDrag",
    "World",
    "ZoraError",
    "__version__",
    "bind",
    "load",
    "save",
]
