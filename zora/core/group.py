"""Groups: components that hold other components, changeable at run time."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any, TypeVar

from zora.core.component import Component

C = TypeVar("C", bound=Component)


class Group(Component, type_name="zora.Group"):
    """An ordered set of member components.

    Members can be added and removed while the model runs; edits made by agents during a
    step are queued by the model and applied after it. A relation whose target is a group
    applies to all its members. ``version`` grows whenever membership anywhere below changes,
    so dependants can cache what they derive from the members.
    """

    _attach_phase = 0

    def __init__(self, name: str | None = None, members: list[Component] | None = None,
                 **props: Any) -> None:
        super().__init__(name, **props)
        self._members: list[Component] = []
        self._version = 0
        self._member_listeners: list[Callable[[Group], None]] = []
        self._member_bindings: list[tuple[str, str, Callable[[Any], Any] | None]] = []
        for member in members or ():
            self.add(member)

    # -- membership ---------------------------------------------------------------------------

    def add(self, component: C) -> C:
        """Add ``component`` as the last member and return it."""
        if not isinstance(component, Component):
            raise TypeError(f"{self.label}: can only add components, not {type(component)!r}")
        if component._removed:
            raise ValueError(f"{component.label} was removed from its model and cannot be reused")
        if component._parent is not None:
            raise ValueError(f"{component.label} is already a member of {component._parent.label}")
        model = self._model
        if model is not None and model._deferring:
            model._queue_edit(self._do_add, component)
            return component
        self._do_add(component)
        return component

    def _do_add(self, component: Component, index: int | None = None) -> None:
        if component._parent is not None:
            raise ValueError(f"{component.label} is already a member of {component._parent.label}")
        component._parent = self
        if index is None:
            self._members.append(component)
        else:
            self._members.insert(index, component)
        if self._model is not None:
            # bodies first, then the relations between them, then the rest (tree order within)
            for node in sorted(component.walk(), key=lambda n: n._attach_phase):
                self._model._adopt(node)
        for source_prop, member_prop, transform in self._member_bindings:
            self._bind_member(component, source_prop, member_prop, transform)
        self._changed()

    def insert(self, index: int, component: C) -> C:
        """Add ``component`` as member number ``index`` (not while the model steps)."""
        if self._model is not None and self._model._deferring:
            raise RuntimeError(f"{self.label}: insert is not allowed during a step; use add")
        self._do_add(component, index)
        return component

    def remove(self, component: Component) -> None:
        """Remove a member (and everything below it) from the group and the model."""
        if component._parent is not self:
            raise ValueError(f"{component.label} is not a member of {self.label}")
        model = self._model
        if model is not None and model._deferring:
            model._queue_edit(self._do_remove, component)
            return
        self._do_remove(component)

    def _do_remove(self, component: Component) -> None:
        if component._parent is not self:
            return  # already removed by an earlier queued edit
        self._members.remove(component)
        nodes = list(component.walk())
        for node in reversed(nodes):
            if self._model is not None:
                self._model._release(node)
            node._detach()
        component._parent = None
        self._changed()

    def clear(self) -> None:
        """Remove every member."""
        for member in list(self._members):
            self.remove(member)

    def _changed(self) -> None:
        node: Group | None = self
        while node is not None:
            node._version += 1
            for listener in tuple(node._member_listeners):
                listener(node)
            node = node._parent

    @property
    def version(self) -> int:
        """Grows whenever membership in this group or any group below it changes."""
        return self._version

    def observe_members(self, callback: Callable[[Group], None]) -> Callable[[], None]:
        """Call ``callback(group)`` when membership changes; returns a function that stops it."""
        self._member_listeners.append(callback)
        return lambda: self._member_listeners.remove(callback)

    def bind_members(self, prop: str, member_prop: str | None = None,
                     transform: Callable[[Any], Any] | None = None) -> None:
        """Keep ``member_prop`` of every member, present and future, in step with ``prop``.

        The paper's example of parameter binding: members follow a property of their group.
        """
        self.property_meta(prop)
        target = member_prop or prop
        self._member_bindings.append((prop, target, transform))
        for member in self._members:
            self._bind_member(member, prop, target, transform)

    def _bind_member(self, member: Component, prop: str, member_prop: str,
                     transform: Callable[[Any], Any] | None) -> None:
        from zora.core.binding import bind

        bind(self, prop, member, member_prop, transform)

    # -- access -------------------------------------------------------------------------------

    @property
    def members(self) -> tuple[Component, ...]:
        """The members, in order."""
        return tuple(self._members)

    def __len__(self) -> int:
        return len(self._members)

    def __iter__(self) -> Iterator[Component]:
        return iter(tuple(self._members))

    def __getitem__(self, index: int) -> Component:
        return self._members[index]

    def __contains__(self, component: object) -> bool:
        return component in self._members

    def walk(self) -> Iterator[Component]:
        yield self
        for member in self._members:
            yield from member.walk()

    def find(self, name: str) -> Component | None:
        """The first component below this group named ``name`` (or at path ``a/b``)."""
        first, _, rest = name.partition("/")
        for node in self.walk():
            if node is not self and node._values.get("name") == first:
                if not rest:
                    return node
                if isinstance(node, Group):
                    found = node.find(rest)
                    if found is not None:
                        return found
        return None
