"""How the GUI names a component: members that share a name are told apart by their index.

163 columns are all called "column"; the tree, the property editor and the status show
``column[12]`` (its place among the group's members, the number the tree's member picker
takes), and ``tree_path`` the whole way down (``twister / swarm / columns / column[12]``).
"""

from __future__ import annotations

from zora.core.component import Component
from zora.core.group import Group
from zora.core.hooks import Bulk


def member_at(group: Group, index: int) -> Component | None:
    """The group's member at ``index`` (a bulk group's row as a handle), or None."""
    if not 0 <= index < len(group):
        return None
    return group[index] if isinstance(group, Bulk) else group.members[index]


def index_in_parent(node: Component) -> int | None:
    """The node's place among its parent's members, or None."""
    parent = node.parent
    if isinstance(parent, Bulk):
        return int(parent.member_index(node))
    if not isinstance(parent, Group):
        return None
    return next((i for i, member in enumerate(parent.members) if member is node), None)


def tree_name(node: Component) -> str:
    """The node's name, with its index where siblings share the name (``column[12]``)."""
    parent = node.parent
    if not isinstance(parent, Group) or isinstance(parent, Bulk):
        return node.name  # a bulk group's members are named net[10] already
    if sum(m.name == node.name for m in parent.members) < 2:
        return node.name
    return f"{node.name}[{index_in_parent(node)}]"


def tree_path(node: Component) -> str:
    """The path from the model down, each part named as the tree names it."""
    parts = []
    current: Component | None = node
    while current is not None:
        parts.append(tree_name(current))
        current = current.parent
    return " / ".join(reversed(parts))
