"""Direct exporters to the formats designers use, found by name in a registry."""

from zora.io.exporters.registry import (
    Exporter,
    Option,
    export,
    exporter_for,
    formats,
    formats_for,
    register_exporter,
)

__all__ = ["Exporter", "Option", "export", "exporter_for", "formats", "formats_for",
           "register_exporter"]
