"""The base of every node in the model tree: a name, a parent, typed properties, events."""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from zora.core import registry
from zora.core.docstrings import properties_section
from zora.core.events import Callback, Change, Observers, Subscription
from zora.core.properties import Property, properties_of

if TYPE_CHECKING:
    from zora.core.group import Group


def _readonly(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        view = value.view()
        view.flags.writeable = False
        return view
    return value


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    return a is b or a == b


class Component:
    """A node of the model tree.

    Subclasses declare ``Property`` attributes; they are validated on every set, saved to
    files and shown in the property editor without further code. Setting an attribute that
    is not a property, a private name (``_x``) or a plain attribute declared by annotation
    on the class (``world: World``) raises ``AttributeError``, so a typo never passes
    silently. Register a subclass for files with ``type_name="pkg.Name"``.
    """

    name = Property("str", "", doc="the component's name in the model tree", saved=True)

    _props: ClassVar[dict[str, Property]] = {}
    _attach_phase: ClassVar[int] = 2  # bodies (0) enter a model before relations (1)
    _declared: ClassVar[frozenset[str]] = frozenset()
    _type_name: ClassVar[str | None] = None

    def __init_subclass__(cls, type_name: str | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._props = properties_of(cls)
        for prop in cls._props.values():
            if prop.kind == "ref" and prop.ref_type is None:
                prop.ref_type = Component  # a reference to any component
        # help(zora.Spring) lists the properties with their units, ranges and docs
        own = vars(cls).get("__doc__") or ""
        cls.__doc__ = inspect.cleandoc(own) + properties_section(cls)
        # public plain attributes are declared by annotation on the class (``world: World``)
        cls._declared = frozenset(
            name for klass in cls.__mro__ for name in vars(klass).get("__annotations__", {})
            if not name.startswith("_")
        )
        if type_name is not None:
            registry.register(cls, type_name)

    def __init__(self, name: str | None = None, **props: Any) -> None:
        object.__setattr__(self, "_values", {})
        self._parent: Group | None = None
        self._model: Any = None
        self._uid: int | None = None
        self._removed = False
        self._observers = Observers()
        for prop in self._props.values():
            if prop.field is None and prop.default is not None:
                self._values[prop.name] = prop.validate(prop.default, type(self).__name__)
        self._values["name"] = name if name is not None else type(self).__name__.lower()
        self._ready = False  # the rules between properties apply once all are set
        self.set_properties(**props)
        self._ready = True
        if type(self)._check is not Component._check:
            for prop_name, prop in self._props.items():
                if prop.field is None:
                    self._check(prop_name, self._values.get(prop_name))

    # -- properties ---------------------------------------------------------------------------

    @classmethod
    def properties(cls) -> dict[str, Property]:
        """The class's properties by name, base classes first."""
        return dict(cls._props)

    def _prop_get(self, prop: Property) -> Any:
        return _readonly(self._values.get(prop.name))

    def _prop_set(self, prop: Property, value: Any) -> None:
        self._values[prop.name] = value

    def property_meta(self, name: str) -> Property:
        """The ``Property`` called ``name``; ``AttributeError`` with a suggestion if none."""
        try:
            return self._props[name]
        except KeyError:
            raise AttributeError(self._unknown(name)) from None

    def get_property(self, name: str) -> Any:
        """The current value of property ``name`` (read-only arrays for vectors)."""
        return self._prop_get(self.property_meta(name))

    def _check(self, name: str, value: Any) -> None:
        """Refuse (``ValueError``) a value that passed its own checks but breaks a rule
        between properties (min <= max) or that the component cannot act on now. Called
        with the candidate value before it is set, the others as they are; a subclass adds
        its rules. The API, files, the CLI and the GUI all go through it."""

    def set_property(self, name: str, value: Any, *, notify: bool = True,
                     check: bool = True) -> None:
        """Validate and set one property (read-only ones included: this is the engine's door)."""
        prop = self.property_meta(name)
        new = prop.validate(value, self)
        if check and self.__dict__.get("_ready", True):
            self._check(name, new)
        old = self._prop_get(prop) if self._observers else None
        self._prop_set(prop, new)
        if notify and self._observers and not _same(old, new):
            self._observers.notify(Change(self, name, old, self._prop_get(prop)))

    def set_properties(self, *, notify: bool = True, **values: Any) -> None:
        """Set several properties at once: each validated, then the rules between them
        checked on the new values together (so ``min`` and ``max`` may move in one call);
        if one is broken, none is changed."""
        for key in values:
            if key not in self._props:
                raise TypeError(self._unknown(key))
        # the rules between properties apply once all are set (and only if the class has any)
        ready = self.__dict__.get("_ready", True) and type(self)._check is not Component._check
        old = {key: self._prop_get(self._props[key]) for key in values} if ready else {}
        for key, value in values.items():
            self.set_property(key, value, notify=notify, check=False)
        if ready:
            try:
                for key in values:
                    self._check(key, self._prop_get(self._props[key]))
            except ValueError:
                for key, value in old.items():
                    self._prop_set(self._props[key], value)
                raise

    def get_properties(self, saved_only: bool = False) -> dict[str, Any]:
        """Current values of the properties by name."""
        return {
            n: self._prop_get(p) for n, p in self._props.items() if p.saved or not saved_only
        }

    def _unknown(self, name: str) -> str:
        hint = difflib.get_close_matches(name, self._props, n=1)
        tail = f"; did you mean {hint[0]!r}?" if hint else ""
        return f"{type(self).__name__} has no property {name!r}{tail}"

    def __setattr__(self, name: str, value: Any) -> None:
        if name.startswith("_") or name in self._declared or hasattr(type(self), name):
            object.__setattr__(self, name, value)
        else:
            raise AttributeError(self._unknown(name))

    # -- events -------------------------------------------------------------------------------

    def observe(self, name: str, callback: Callback) -> Subscription:
        """Call ``callback(change)`` whenever property ``name`` changes (``"*"``: any)."""
        if name != "*":
            self.property_meta(name)
        return self._observers.add(name, callback)

    # -- tree ---------------------------------------------------------------------------------

    @property
    def parent(self) -> Group | None:
        """The group this component is a member of, if any."""
        return self._parent

    @property
    def model(self) -> Any:
        """The model this component belongs to, or ``None`` while it is not in one."""
        return self._model

    @property
    def uid(self) -> int | None:
        """The id the model gave this component; stable for its life, saved in files."""
        return self._uid

    @uid.setter
    def uid(self, value: int) -> None:
        """Choose the id before the component joins a model (a file reader keeps the saved
        ids this way); a model keeps ids unique and gives the next free one otherwise."""
        if self._model is not None:
            raise ValueError(f"{self.label} is in a model: its uid is fixed")
        self._uid = int(value)

    @property
    def removed(self) -> bool:
        """True once the component was removed from its model."""
        return self._removed

    @property
    def path(self) -> str:
        """The names from the root down to this component, joined by ``/``."""
        parts = []
        node: Component | None = self
        while node is not None:
            parts.append(node._values.get("name", "?"))
            node = node._parent
        return "/".join(reversed(parts))

    @property
    def label(self) -> str:
        """A short description for messages: type and path."""
        return f"{type(self).__name__} {self.path!r}"

    def walk(self) -> Iterator[Component]:
        """This component and everything below it, depth first, in member order."""
        yield self

    def _attach(self, model: Any) -> None:
        """Called when the component enters ``model``'s tree (physics creates rows here)."""
        self._model = model

    def _detach(self) -> None:
        """Called when the component leaves its model (physics frees rows here)."""
        self._model = None
        self._removed = True

    def __repr__(self) -> str:
        return f"<{self.label}>"
