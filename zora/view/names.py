"""How the GUI names a component: members that share a name are told apart by their index.

163 columns are all called "column"; the tree, the property editor and the status show
``column[12]``, and ``tree_path`` the whole way down (``twister / swarm / columns /
column[12]``).
"""

from __future__ import annotations

from zora.core.component import Component
from zora.core.group import Group
from zora.physics.bodies import ParticleGroup


def members_of(group: Group) -> list[Component]:
    """A group's members in order (a particle group's particles as handles)."""
    return list(group) if isinstance(group, ParticleGroup) else list(group.members)


def index_in_parent(node: Component) -> int | None:
    """The node's place among its parent's members, or None."""
    parent = node.parent
    if not isinstance(parent, Group):
        return None
    if isinstance(parent, ParticleGroup):
        return int(parent.index_of_id(node.id))
    for i, member in enumerate(parent.members):
        if member is node:
            return i
    return None


def tree_name(node: Component) -> str:
    """The node's name, with its index where siblings share the name (``column[12]``)."""
    parent = node.parent
    if not isinstance(parent, Group) or isinstance(parent, ParticleGroup):
        return node.name  # a particle group's members are named net[10] already
    same = [m for m in parent.members if m.name == node.name]
    if len(same) < 2:
        return node.name
    return f"{node.name}[{next(i for i, m in enumerate(same) if m is node)}]"


def tree_path(node: Component) -> str:
    """The path from the model down, each part named as the tree names it."""
    parts = []
    current: Component | None = node
    while current is not None:
        parts.append(tree_name(current))
        current = current.parent
    return " / ".join(reversed(parts))
