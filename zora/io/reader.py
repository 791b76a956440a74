"""Loading a model: one generic reader driven by the type registry and Property metadata.

Files name component types, never Python modules, so loading imports nothing the file
names. Every value is checked by its Property (kind, range, finiteness); any problem is a
``FileFormatError`` naming the file, the line and the reason, and no model is returned.

A component is rebuilt by calling its class with the saved properties and arrays that
its constructor names (so constructor parameters are named like properties), then
setting the remaining properties and adding it to its group at its saved place. Once
every component is built, each one's array properties (``<array>`` elements: bulk state
such as positions or faces) are set, so their rules may look at the others (a mesh's
faces at its nodes).
"""

from __future__ import annotations

import bisect
import inspect
import json
import os
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
from lxml import etree

from zora.core import registry
from zora.core.component import Component
from zora.core.errors import UnstableStep
from zora.core.group import Group
from zora.io.codec import DecodeError, decode, decode_array, parse_ref
from zora.io.errors import FileFormatError
from zora.io.safexml import parse_bytes, parse_file
from zora.io.writer import FORMAT_VERSION
from zora.model import Model

_STRUCTURAL = {"type", "id", "next_id"}


@cache
def schema() -> etree.XMLSchema:
    """The shipped XSD of the model file format."""
    text = resources.files("zora.io").joinpath("zora.xsd").read_bytes()
    return etree.XMLSchema(etree.fromstring(text))


def check_document(tree: etree._ElementTree,
                   path: str | os.PathLike[str]) -> list[FileFormatError]:
    """Problems with the document's envelope and its schema."""
    root = tree.getroot()
    if root.tag != "zora":
        return [FileFormatError(path, f"not a ZORA file (root element <{root.tag}>, "
                                      f"expected <zora>)", root.sourceline)]
    version = root.get("format")
    if version != FORMAT_VERSION:
        return [FileFormatError(path, f"unknown format version {version!r} (this zora "
                                      f"reads version {FORMAT_VERSION})", root.sourceline)]
    xsd = schema()
    if xsd.validate(tree):
        return []
    return [FileFormatError(path, e.message, e.line) for e in xsd.error_log]


class _Reader:
    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = path
        self.built: dict[int, Component] = {}
        self.order: dict[int, int] = {}  # uid -> document position, for member order
        self.restoring: list[tuple] = []  # arrays to set once every component is built

    def fail(self, el: etree._Element, reason: str) -> FileFormatError:
        return FileFormatError(self.path, reason, el.sourceline)

    # -- values -------------------------------------------------------------------------------

    def properties(self, el: etree._Element, cls: type) -> tuple[dict[str, Any], dict]:
        """Decoded property values and the refs still to resolve (name -> (uid, index))."""
        props = cls.properties()
        values: dict[str, Any] = {}
        refs: dict[str, tuple[int, int | None]] = {}
        for name, text in el.attrib.items():
            if name in _STRUCTURAL:
                continue
            prop = props.get(name)
            if prop is None or not prop.saved:
                raise self.fail(el, f"{registry.type_name_of(cls)} has no saved property "
                                    f"{name!r}")
            try:
                if prop.kind == "ref":
                    refs[name] = parse_ref(text)
                else:
                    values[name] = decode(prop, text)
            except DecodeError as exc:
                raise self.fail(el, f"property {name!r}: {exc}") from None
        for name, prop in props.items():  # what a file from before the property means
            if prop.saved and prop.absent is not None and prop.file_name not in el.attrib:
                values[name] = prop.absent
        return values, refs

    def arrays(self, el: etree._Element, cls: type) -> dict[str, tuple[Any, np.ndarray]]:
        """The ``<array>`` elements by name: (element, decoded array)."""
        names = {p.file_name for p in cls.properties().values() if p.kind == "array" and p.saved}
        out = {}
        for child in el.findall("array"):
            name = child.get("name")
            if name not in names:
                raise self.fail(child, f"{registry.type_name_of(cls)} has no saved array "
                                       f"property {name!r}")
            try:
                out[name] = child, decode_array(child.get("dtype"), child.get("shape"),
                                                child.text)
            except DecodeError as exc:
                raise self.fail(child, f"array {name!r}: {exc}") from None
        return out

    def restore(self, el: etree._Element, component: Component, arrays: dict,
                taken: set[str]) -> None:
        """Set the array properties from the file once ``component`` is in its model, all
        in one call (so the rules between them see them together)."""
        values = {}
        for prop in component.properties().values():
            if prop.kind != "array" or prop.file_name not in arrays:
                continue
            child, value = arrays[prop.file_name]
            if not prop.readonly:
                values[prop.name] = value
            elif prop.file_name not in taken:
                raise self.fail(child, f"array {prop.file_name!r} is read-only and not a "
                                       f"constructor parameter: it cannot be restored")
        try:
            component.set_properties(notify=False, **values)
        except (ValueError, TypeError, KeyError) as exc:
            # an array that fails its own checks is named by its <array> element's line
            props = component.properties()
            child = next((arrays[props[name].file_name][0] for name, value in values.items()
                          if not _valid(props[name], value)), el)
            raise self.fail(child, str(exc)) from None

    def resolve(self, el: etree._Element, refs: dict) -> dict[str, Any] | None:
        """Refs as components, or ``None`` if one of them is not built yet."""
        out = {}
        for name, (uid, index) in refs.items():
            target = self.built.get(uid)
            if target is None:
                return None
            if index is not None:
                try:
                    target = target[index]
                except (IndexError, TypeError, ValueError):
                    raise self.fail(el, f"property {name!r}: {uid}[{index}] does not "
                                        f"exist") from None
            out[name] = target
        return out

    # -- components ---------------------------------------------------------------------------

    def construct(self, el: etree._Element, cls: type, values: dict,
                  arrays: dict) -> tuple[Component, set[str]]:
        params = inspect.signature(cls.__init__).parameters
        kwargs: dict[str, Any] = {}
        for name, param in list(params.items())[1:]:
            if param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
                continue
            if name in arrays:
                kwargs[name] = arrays[name][1]
            elif name in values:
                kwargs[name] = values[name]
            elif param.default is inspect.Parameter.empty:
                raise self.fail(el, f"cannot rebuild {registry.type_name_of(cls)}: its "
                                    f"constructor needs {name!r}, which is not a saved "
                                    f"property (name constructor parameters like properties)")
        try:
            component = cls(**kwargs)
            component.set_properties(notify=False, **{
                name: value for name, value in values.items()
                if name not in kwargs or name in arrays})
        except (ValueError, TypeError) as exc:
            raise self.fail(el, str(exc)) from None
        return component, set(kwargs) & set(arrays)

    def build(self, el: etree._Element, parent: Group) -> bool:
        """Build one component element into ``parent``; False if a reference is not ready."""
        try:
            cls = registry.lookup(el.get("type"))
        except KeyError as exc:
            raise self.fail(el, str(exc.args[0])) from None
        values, refs = self.properties(el, cls)
        resolved = self.resolve(el, refs)
        if resolved is None:
            return False
        values.update(resolved)
        arrays = self.arrays(el, cls)
        component, taken = self.construct(el, cls, values, arrays)
        uid = int(el.get("id"))
        component.uid = uid
        siblings = [self.order[m.uid] for m in parent.members]
        try:
            parent.insert(bisect.bisect(siblings, self.order[uid]), component)
        except (ValueError, TypeError, KeyError) as exc:
            raise self.fail(el, str(exc)) from None
        if arrays:
            self.restoring.append((el, component, arrays, taken))
        self.built[uid] = component
        return True

    def model(self, el: etree._Element) -> Model:
        values, refs = self.properties(el, Model)
        if refs:
            raise self.fail(el, "the model cannot hold references")
        clock = {k: values.pop(k) for k in ("time", "step_count") if k in values}
        try:
            model = Model(**{k: v for k, v in values.items()
                             if k in ("name", "dt", "integrator", "substeps", "seed")})
            for name, value in values.items():
                model.set_property(name, value, notify=False)
            for name, value in clock.items():
                model.set_property(name, value, notify=False)
        except (ValueError, TypeError) as exc:
            raise self.fail(el, str(exc)) from None
        rng_el = el.find("rng")
        try:
            state = json.loads(rng_el.get("state"))
            if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
                raise ValueError("expected a PCG64 state")
            model.rng = np.random.Generator(np.random.PCG64())
            model.rng.bit_generator.state = state
        except (ValueError, TypeError, KeyError) as exc:
            raise self.fail(rng_el, f"bad random generator state: {exc}") from None
        self.built[int(el.get("id"))] = model
        return model

    def read(self, tree: etree._ElementTree) -> Model:
        model_el = tree.getroot().find("model")
        model = self.model(model_el)
        elements = list(model_el.iter("component"))
        for position, el in enumerate(elements):
            uid = int(el.get("id"))
            if uid in self.order or uid == model.uid:
                raise self.fail(el, f"duplicate id {uid}")
            self.order[uid] = position
        known = set(self.order) | {model.uid}
        types = registry.registered()
        for el in elements:
            cls = types.get(el.get("type"))
            if cls is None:
                continue  # reported when the element is built
            for name, prop in cls.properties().items():
                text = el.get(name)
                if prop.kind != "ref" or text is None:
                    continue
                try:
                    uid, _ = parse_ref(text)
                except DecodeError as exc:
                    raise self.fail(el, f"property {name!r}: {exc}") from None
                if uid not in known:
                    raise self.fail(el, f"property {name!r} refers to missing id {uid}")
        waiting = [(el, el.getparent()) for el in elements]
        while waiting:
            left = []
            for el, parent_el in waiting:
                parent_uid = int(parent_el.get("id"))
                parent = self.built.get(parent_uid)
                if parent is None or not self.build(el, parent):
                    left.append((el, parent_el))
            if len(left) == len(waiting):
                raise self.fail(left[0][0], "circular references between components")
            waiting = left
        for job in self.restoring:  # in document order, once every component is there
            self.restore(*job)
        try:
            model.next_uid = max(int(model_el.get("next_id")), max(known) + 1)
        except ValueError:
            raise self.fail(model_el, "bad next_id") from None
        return model


def _valid(prop: Any, value: Any) -> bool:
    try:
        prop.validate(value)
    except ValueError:
        return False
    return True


def load(path: str | os.PathLike[str]) -> Model:
    """Read a model saved by ``save``; it continues exactly as the saved one would have.

    Raises ``FileFormatError`` (file, line, reason) for anything malformed, hostile,
    of an unknown version or type, out of range, or not finite.
    """
    return _read_tree(parse_file(path), path)


def loads(data: bytes, source: str = "<memory>") -> Model:
    """Read a model from the bytes ``to_bytes`` wrote (``source`` names it in messages)."""
    return _read_tree(parse_bytes(data, source), source)


def _read_tree(tree: etree._ElementTree, path: str | os.PathLike[str]) -> Model:
    problems = check_document(tree, path)
    if problems:
        raise problems[0]
    return _Reader(path).read(tree)


def validate_file(path: str | os.PathLike[str]) -> list[str]:
    """Every problem found in the file (schema, then content, then a time step too long
    to run: ``Model.check_step``), one line each."""
    try:
        tree = parse_file(path)
        problems = check_document(tree, path)
        if not problems:
            _Reader(path).read(tree).check_step()
    except FileFormatError as exc:
        problems = [exc]
    except UnstableStep as exc:
        problems = [f"{path}: {exc}"]
    return [str(p) for p in problems]
