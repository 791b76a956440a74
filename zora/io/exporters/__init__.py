"""Direct exporters to the formats designers use, found by name in a registry."""

from zora.io.exporters.registry import export, exporter_for, formats, register_exporter

__all__ = ["export", "exporter_for", "formats", "register_exporter"]
