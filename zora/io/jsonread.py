"""Reading a JSON input file (habitats, scenes) with one-line errors: file, line, reason."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def read_json(path: str | os.PathLike[str], error: type[Exception]) -> Any:
    """The parsed JSON at ``path``; ``error`` (file:line: reason) if it cannot be read."""
    p = Path(path)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{p}: no such file") from None
    except IsADirectoryError:
        raise error(f"{p}: is a folder, not a file") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        line = getattr(exc, "lineno", None)
        where = f"{p}:{line}" if line else str(p)
        raise error(f"{where}: not valid JSON: {getattr(exc, 'msg', exc)}") from None
