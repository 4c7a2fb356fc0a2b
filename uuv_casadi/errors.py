"""Errors the command line reports as one line (exit code 2) instead of a traceback."""

from __future__ import annotations

#: Longest message a `UserError` prints (characters, one line). A message is printed whole:
#: only a pathological one (a path of thousands of characters) reaches this, and is cut at
#: its end with the count of what was left out, never in the middle.
MAX_MESSAGE_CHARS = 2000


def one_line(text: object, limit: int = MAX_MESSAGE_CHARS) -> str:
    """`text` as one printable line: control characters escaped; whole when it fits in
    `limit` characters, else cut at its end with the number of characters left out
    (``... (+123 characters)``), so what a message starts with (file, key) is always kept
    and nothing is elided from its middle."""
    raw = str(text)
    clean = "".join(c if c.isprintable() else repr(c)[1:-1] for c in raw)
    if len(clean) <= limit:
        return clean
    cut = max(limit - len(f"... (+{len(clean)} characters)"), 0)
    return f"{clean[:cut]}... (+{len(clean) - cut} characters)"


#: Exit code of `run` and `suite` when a mission does not dock (0: docked; 2: bad input;
#: 130: interrupted).
MISSION_FAILED = 3


class UserError(Exception):
    """An error caused by the user's input or environment, reported as one line."""


class ConfigError(UserError):
    """A configuration or parameter file is malformed.

    The message names the file, the key path inside it and what was expected, e.g.
    ``models/x.yaml: rigid_body.mass_kg: expected a positive number, got -3``: one
    printable line, whole (`one_line`: at most `MAX_MESSAGE_CHARS`, cut only at its end).
    """

    def __init__(self, source: str, key: str, expected: str) -> None:
        self.source = source
        self.key = key
        self.expected = expected
        parts = [str(source)] + ([str(key)] if key else []) + [str(expected)]
        super().__init__(one_line(": ".join(parts)))
