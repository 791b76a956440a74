"""Parsing XML that may be hostile: no DTDs, no entities, no network, no huge trees.

A document type declaration is refused before parsing, so entity-expansion bombs
("billion laughs") and external entities (XXE) are rejected without expanding or
reading anything; the parser itself is also configured never to resolve entities,
load a DTD or touch the network.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from lxml import etree

from zora.io.errors import FileFormatError

_DOCTYPE = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
MAX_BYTES = 2 * 1024**3


def safe_parser() -> etree.XMLParser:
    """An lxml parser that resolves nothing and loads nothing."""
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                           dtd_validation=False, huge_tree=False, remove_comments=True)


def parse_bytes(data: bytes, path: str | os.PathLike[str]) -> etree._ElementTree:
    """Parse ``data`` (read from ``path``, for messages) safely."""
    match = _DOCTYPE.search(data)
    if match:
        line = data.count(b"\n", 0, match.start()) + 1
        raise FileFormatError(path, "document type declarations (DTD, entities) are not "
                                    "allowed", line)
    try:
        return etree.ElementTree(etree.fromstring(data, safe_parser()))
    except etree.XMLSyntaxError as exc:
        line = exc.position[0] if exc.position else None
        message = exc.msg.split(", line")[0] if exc.msg else "malformed XML"
        raise FileFormatError(path, f"malformed XML: {message}", line) from None


def parse_file(path: str | os.PathLike[str]) -> etree._ElementTree:
    """Read and safely parse the XML file at ``path``."""
    p = Path(path)
    if p.is_dir():
        raise FileFormatError(path, "is a folder, not a model file (give the state.xml in it)")
    if not p.is_file():
        raise FileFormatError(path, "no such file")
    if p.stat().st_size > MAX_BYTES:
        raise FileFormatError(path, f"file is larger than {MAX_BYTES} bytes")
    return parse_bytes(p.read_bytes(), path)
