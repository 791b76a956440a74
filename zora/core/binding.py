"""Parameter binding: keep a target property in step with a source property."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from zora.core.component import Component
from zora.core.events import Change, Subscription


class Binding:
    """A live link ``source.prop -> target.prop``; ``unbind()`` ends it."""

    def __init__(self, source: Component, source_prop: str, target: Component,
                 target_prop: str, transform: Callable[[Any], Any] | None) -> None:
        source.property_meta(source_prop)
        target.property_meta(target_prop)
        self.source, self.source_prop = source, source_prop
        self.target, self.target_prop = target, target_prop
        self.transform = transform
        self._busy = False
        self._subscription: Subscription | None = source.observe(source_prop, self._on_change)
        self._push(getattr(source, source_prop))

    def _push(self, value: Any) -> None:
        if self._busy or self.target.removed:
            return  # a cycle of bindings stops here instead of recursing forever
        self._busy = True
        try:
            self.target.set_property(
                self.target_prop, self.transform(value) if self.transform else value
            )
        finally:
            self._busy = False

    def _on_change(self, change: Change) -> None:
        self._push(change.new)

    def unbind(self) -> None:
        """Stop following the source."""
        if self._subscription is not None:
            self._subscription.cancel()
            self._subscription = None


def bind(source: Component, source_prop: str, target: Component, target_prop: str,
         transform: Callable[[Any], Any] | None = None) -> Binding:
    """Set ``target.target_prop`` now and whenever ``source.source_prop`` changes.

    ``transform`` maps the source value to the target value (default: the same value).
    Example: ``zora.bind(group, "radius", node_spring, "rest_length")``.
    """
    return Binding(source, source_prop, target, target_prop, transform)
