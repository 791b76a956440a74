"""The model tree panel: folders that stay put while the model runs.

Groups are folders labelled with their member count, which is updated in place; the tree
is rebuilt only when the members it lists change (a big group lists none: its members are
picked by index). Members that share a name are told apart by their index, ``column[12]``.
Selecting a component in the 3D view reveals it: the folders above it open and a big
group's index picker shows its number.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from zora.core.component import Component
from zora.core.group import Group
from zora.core.hooks import Bulk
from zora.view.names import index_in_parent, member_at, tree_name, tree_path
from zora.view.panels import serialised
from zora.view.session import Session

BIG_GROUP = 12  # groups with more members are shown as counts; pick members by index


def is_big(node: Component) -> bool:
    """True for groups the tree shows as a count and an index picker."""
    return isinstance(node, Bulk) or (isinstance(node, Group) and len(node) > BIG_GROUP)


class TreePanel:
    """The model tree as collapsible folders; big groups show counts and an index picker.

    Args:
        gui: viser's GUI API.
        session: the running model.
        select: called with the component a user picks in the tree.
    """

    def __init__(self, gui: Any, session: Session,
                 select: Callable[[Component], None]) -> None:
        self.gui = gui
        self.session = session
        self.select = select
        self.folder = gui.add_folder("Model tree")
        with self.folder:
            self.selected_text = gui.add_markdown("Nothing selected.")
        self.handles: list[Any] = []
        self.structure: tuple = ()
        self.rebuilds = 0
        self.groups: dict[int, tuple[Any, Group]] = {}  # uid -> (folder, group)
        self.pickers: dict[int, Any] = {}  # uid of a big group -> its index box
        self.open: set[int] = set()  # uids of the folders opened to reveal a selection
        self.selected: Component | None = None
        self._last = 0.0

    def _structure(self) -> tuple:
        """What the tree lists: the shown nodes and their depth, not the big groups'
        counts (those change in place)."""
        out = []

        def visit(node: Component, depth: int) -> None:
            big = is_big(node)
            out.append((node.uid, depth, big))
            if isinstance(node, Group) and not big:
                for member in node.members:
                    visit(member, depth + 1)

        visit(self.session.model, 0)
        return tuple(out)

    @serialised
    def refresh(self, force: bool = False) -> None:
        """Update the counts in place (about once a second); rebuild only if the listed
        members changed (or ``force``)."""
        now = time.perf_counter()
        if not force and now - self._last < 1.0:
            return
        self._last = now
        with self.session.lock:
            structure = self._structure()
            if structure != self.structure or force:
                self.structure = structure
                self._rebuild()
                return
            for folder, group in self.groups.values():
                label = self._label(group)
                if folder.label != label:
                    folder.label = label
            for uid, box in self.pickers.items():
                group = self.groups[uid][1]
                top = max(len(group) - 1, 0)
                if box.max != top:
                    box.max = top

    @serialised
    def reveal(self, component: Component | None) -> None:
        """Show ``component`` as selected: its path at the top, the folders above it open,
        its number in a big group's picker."""
        with self.session.lock:
            self._reveal(component)

    def _show_selected(self, component: Component | None) -> bool:
        """Write which component is selected at the top; false if none (or it is gone)."""
        self.selected = component
        if component is None or component.removed:
            self.selected_text.content = "Nothing selected."
            return False
        self.selected_text.content = f"Selected: **{tree_path(component)}**"
        return True

    def _reveal(self, component: Component | None) -> None:
        if not self._show_selected(component):
            return
        above = set()
        node = component.parent
        while node is not None:
            above.add(node.uid)
            node = node.parent
        if not above <= self.open:
            self.open = above
            self._rebuild()
        parent = component.parent
        if parent is not None and parent.uid in self.pickers:
            i = index_in_parent(component)
            if i is not None:
                self.pickers[parent.uid].value = i

    def _label(self, group: Group) -> str:
        return f"{tree_name(group)} · {type(group).__name__} · {len(group)}"

    def _rebuild(self) -> None:
        for handle in reversed(self.handles):
            handle.remove()
        self.handles, self.groups, self.pickers = [], {}, {}
        self.rebuilds += 1
        with self.folder:
            self._node(self.session.model, top=True)

    def _node(self, node: Component, top: bool = False) -> None:
        gui = self.gui
        if not isinstance(node, Group):
            button = gui.add_button(f"{tree_name(node)} · {type(node).__name__}")
            button.on_click(lambda _, n=node: self._pick(n))
            self.handles.append(button)
            return
        folder = gui.add_folder(self._label(node),
                                expand_by_default=top or node.uid in self.open)
        self.handles.append(folder)
        self.groups[node.uid] = (folder, node)
        with folder:
            button = gui.add_button(f"select {tree_name(node)}")
            button.on_click(lambda _, n=node: self._pick(n))
            if is_big(node):
                index = gui.add_number("member #", 0, min=0, max=max(len(node) - 1, 0),
                                       step=1)
                pick = gui.add_button("select member")
                self.pickers[node.uid] = index

                def pick_member(_: Any, group: Group = node, box: Any = index) -> None:
                    with self.session.lock:
                        chosen = member_at(group, int(box.value))
                    if chosen is not None:
                        self._pick(chosen)

                pick.on_click(pick_member)
            else:
                for member in node.members:
                    self._node(member)

    def _pick(self, node: Component) -> None:
        """A click in the tree: select the node (the tree shows it already)."""
        self.select(node)
        with self.session.lock:
            self._show_selected(node)
