"""Errors the command line reports as one line (exit code 2) instead of a traceback."""

from __future__ import annotations


class UserError(Exception):
    """An error caused by the user's input or environment, reported as one line."""


class ConfigError(UserError):
    """A configuration or parameter file is malformed.

    The message names the file, the key path inside it and what was expected, e.g.
    ``models/x.yaml: rigid_body.mass_kg: expected a positive number, got -3``.
    """

    def __init__(self, source: str, key: str, expected: str) -> None:
        self.source = source
        self.key = key
        self.expected = expected
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {expected}")
