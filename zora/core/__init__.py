"""The model tree: components, typed properties, groups, events, binding, type registry.

This layer knows nothing of physics, files or screens.
"""

from zora.core.binding import Binding, bind
from zora.core.component import Component
from zora.core.errors import SimulationDiverged, StaleHandleError, UnstableStep, ZoraError
from zora.core.events import Change, Subscription
from zora.core.group import Group
from zora.core.properties import Property, properties_of

__all__ = [
    "Binding",
    "Change",
    "Component",
    "Group",
    "Property",
    "SimulationDiverged",
    "StaleHandleError",
    "Subscription",
    "UnstableStep",
    "ZoraError",
    "bind",
    "properties_of",
]
