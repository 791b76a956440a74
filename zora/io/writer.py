"""Saving a model: one generic writer driven by Property metadata and the type registry."""

from __future__ import annotations

import json
import os

from lxml import etree

from zora._version import __version__
from zora.core.component import Component
from zora.core.group import Group
from zora.core.registry import type_name_of
from zora.io.atomic import write_atomic
from zora.io.codec import encode, encode_array
from zora.model import Model

FORMAT_VERSION = "1"


def _element(component: Component, tag: str) -> etree._Element:
    el = etree.Element(tag)
    el.set("type", type_name_of(type(component)))
    el.set("id", str(component.uid))
    arrays = []
    for name, prop in component.properties().items():
        if not prop.saved:
            continue
        value = component.get_property(name)
        if prop.kind == "array":
            if value is not None:
                arrays.append((prop.file_name, value))
            continue
        text = encode(prop, value)
        if text is not None:
            el.set(name, text)
    for name, arr in arrays:  # bulk state as <array> elements, after the attributes
        attrs, text = encode_array(arr)
        child = etree.SubElement(el, "array", name=name, **attrs)
        child.text = text
    if isinstance(component, Group):
        for member in component.members:
            el.append(_element(member, "component"))
    return el


def to_xml(model: Model) -> etree._ElementTree:
    """The model's whole state as an XML tree."""
    root = etree.Element("zora", format=FORMAT_VERSION, generator=f"zora {__version__}")
    el = _element(model, "model")
    el.set("next_id", str(model.next_uid))
    rng = etree.Element("rng", state=json.dumps(model.rng.bit_generator.state,
                                                sort_keys=True))
    el.insert(0, rng)
    root.append(el)
    return etree.ElementTree(root)


def to_bytes(model: Model) -> bytes:
    """The model file's bytes (UTF-8 XML)."""
    return etree.tostring(to_xml(model), xml_declaration=True, encoding="UTF-8",
                          pretty_print=True)


def save(model: Model, path: str | os.PathLike[str]) -> None:
    """Write the model's whole state to ``path`` (atomically: the old file survives a failure).

    The file holds every saved property of every component, array-backed groups as
    compact arrays, the clock, integrator settings and the random generator's state, so
    ``load(path)`` continues exactly where this model is.
    """
    data = to_bytes(model)
    write_atomic(path, lambda stream: stream.write(data))
