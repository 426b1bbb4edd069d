"""Typed errors shared by every module.

``BadInput`` is raised for anything a user wrote wrong (a scene, a map, a parameter, a log file). The CLI
turns it into one line, ``gridnav: error: <file>: <field>: <message>``, and exit code 2, never a traceback.
"""

from __future__ import annotations


class GridnavError(Exception):
    """Base class of every error this package raises on purpose."""


class BadInput(GridnavError):
    """A user-supplied input is wrong. ``source`` names the file (or "--set", "<scene>"), ``field`` the
    dotted path of the offending entry ("planner.precision[2]")."""

    def __init__(self, source: str | None, field: str | None, message: str) -> None:
        self.source = source
        self.field = field
        self.message = message
        super().__init__(self.line())

    def line(self) -> str:
        parts = [p for p in (self.source, self.field) if p]
        return ": ".join([*parts, self.message])

    def located(self, source: str | None = None, prefix: str | None = None) -> BadInput:
        """The same error with a file name filled in and/or a field prefix prepended."""
        field = self.field
        if prefix:
            field = (
                prefix
                if not field
                else (f"{prefix}{field}" if field.startswith("[") else f"{prefix}.{field}")
            )
        return BadInput(self.source or source, field, self.message)


class LogFormatError(BadInput):
    """A file is not an MCAP log, or not one written by gridnav_bullet."""
