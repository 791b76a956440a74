"""XSLT 1.0 transforms of saved models: the paper's digital chain to CAD and CAM.

User stylesheets run sandboxed: no file reads or writes, no directory creation, no
network (lxml ``XSLTAccessControl``), and they are parsed like any hostile XML (no DTD,
no entities). The stylesheets that ship are examples to copy (``zora export --list``).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from lxml import etree

from zora.io.errors import FileFormatError
from zora.io.safexml import parse_file

_SANDBOX = etree.XSLTAccessControl(read_file=False, write_file=False, create_dir=False,
                                   read_network=False, write_network=False)


def shipped_stylesheets() -> dict[str, Path]:
    """Name -> path of the example stylesheets in the package."""
    folder = resources.files("zora.io").joinpath("stylesheets")
    return {Path(str(p)).stem: Path(str(p)) for p in folder.iterdir()
            if str(p).endswith(".xsl")}


def resolve_stylesheet(name_or_path: str) -> Path:
    """A shipped stylesheet's name or a path to a stylesheet file."""
    shipped = shipped_stylesheets()
    if name_or_path in shipped:
        return shipped[name_or_path]
    return Path(name_or_path)


def transform(model_path: str | os.PathLike[str], sheet_path: str | os.PathLike[str]) -> bytes:
    """Apply the stylesheet to the saved model; returns the result's bytes."""
    doc = parse_file(model_path)
    sheet_doc = parse_file(sheet_path)
    try:
        xslt = etree.XSLT(sheet_doc, access_control=_SANDBOX)
    except etree.XSLTParseError as exc:
        raise FileFormatError(sheet_path, f"not a valid XSLT 1.0 stylesheet: {exc}") from None
    try:
        result = xslt(doc)
    except etree.XSLTApplyError as exc:
        entry = xslt.error_log.last_error if len(xslt.error_log) else None
        line = entry.line if entry is not None and entry.line else None
        reason = str(exc) or (entry.message if entry is not None else "transform failed")
        if "access" in reason.lower() or "forbidden" in reason.lower() or \
                "denied" in reason.lower():
            reason = f"stylesheet tried to read or write a file or the network: {reason}"
        raise FileFormatError(sheet_path, f"transform failed: {reason}", line) from None
    for entry in xslt.error_log:
        if "denied" in entry.message.lower() or "forbidden" in entry.message.lower():
            raise FileFormatError(sheet_path, "stylesheet tried to read or write a file or "
                                              f"the network: {entry.message}", entry.line)
    return bytes(result)
