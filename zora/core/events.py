"""Change events: who is told when a property changes, and what they are told."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Change:
    """One property change: ``component.name`` went from ``old`` to ``new``."""

    component: Any
    name: str
    old: Any
    new: Any


Callback = Callable[[Change], None]


class Subscription:
    """Returned by ``observe``; call ``cancel()`` to stop receiving changes."""

    __slots__ = ("_callback", "_name", "_observers")

    def __init__(self, observers: Observers, name: str, callback: Callback) -> None:
        self._observers = observers
        self._name = name
        self._callback = callback

    def cancel(self) -> None:
        self._observers.remove(self._name, self._callback)


class Observers:
    """Callbacks per property name; ``"*"`` receives every change."""

    __slots__ = ("_by_name",)

    def __init__(self) -> None:
        self._by_name: dict[str, list[Callback]] = {}

    def add(self, name: str, callback: Callback) -> Subscription:
        self._by_name.setdefault(name, []).append(callback)
        return Subscription(self, name, callback)

    def remove(self, name: str, callback: Callback) -> None:
        callbacks = self._by_name.get(name, [])
        if callback in callbacks:
            callbacks.remove(callback)

    def notify(self, change: Change) -> None:
        for key in (change.name, "*"):
            for callback in tuple(self._by_name.get(key, ())):
                callback(change)

    def __bool__(self) -> bool:
        return any(self._by_name.values())
