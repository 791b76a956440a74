"""An exporter's declared option (``zora export --opt name=value``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Option:
    """One option of an exporter: ``name``, a type (int, float, str), its default, an
    inclusive range for numbers or the allowed values for text, and what it does."""

    name: str
    kind: type
    default: Any
    doc: str
    low: float | None = None
    high: float | None = None
    choices: tuple[Any, ...] | None = None
    unit: str = ""

    def parse(self, text: str, fmt: str) -> Any:
        """The value of ``text`` for this option, or ``ValueError`` saying why not."""
        where = f"--opt {self.name}={text} ({fmt})"
        try:
            value = self.kind(text)
        except ValueError:
            raise ValueError(f"{where}: expected {self.kind.__name__}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{where}: must be a finite number")
        if self.choices is not None and value not in self.choices:
            raise ValueError(f"{where}: choose one of {', '.join(map(str, self.choices))}")
        if (self.low is not None and value < self.low) or \
                (self.high is not None and value > self.high):
            raise ValueError(f"{where}: must be within {self.low}..{self.high} {self.unit}"
                             .rstrip())
        return value
