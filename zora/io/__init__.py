"""Files: generic XML save and load of the whole model state, XSLT, and exporters.

This layer reads components only through their Property metadata (bulk state too: it is
a kind of property, ``array``) and the type registry.
"""

from zora.io.errors import FileFormatError
from zora.io.reader import load, loads, validate_file
from zora.io.writer import FORMAT_VERSION, save, to_bytes

__all__ = ["FORMAT_VERSION", "FileFormatError", "load", "loads", "save", "to_bytes",
           "validate_file"]
