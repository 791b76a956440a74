"""The error raised for a file that cannot be read: it names the file, line and reason."""

from __future__ import annotations

import os

from zora.core.errors import ZoraError


class FileFormatError(ZoraError, ValueError):
    """A file is malformed, hostile or not what ZORA expects."""

    def __init__(self, path: str | os.PathLike[str], reason: str, line: int | None = None):
        where = f"{os.fspath(path)}:{line}" if line else os.fspath(path)
        super().__init__(f"{where}: {reason}")
        self.path = os.fspath(path)
        self.line = line
        self.reason = reason
