"""Errors the command line reports as one line (exit code 2) instead of a traceback."""

from __future__ import annotations

#: Longest message a `UserError` prints (characters, one line).
MAX_MESSAGE_CHARS = 200


def one_line(text: object, limit: int = MAX_MESSAGE_CHARS) -> str:
    """`text` as one printable line of at most `limit` characters: control characters
    escaped, the middle elided with '...' when too long."""
    raw = str(text)
    clean = "".join(c if c.isprintable() else repr(c)[1:-1] for c in raw)
    if len(clean) <= limit:
        return clean
    head = (limit - 3) * 2 // 3
    return clean[:head] + "..." + clean[len(clean) - (limit - 3 - head) :]


#: Exit code of `run` and `suite` when a mission does not dock (0: docked; 2: bad input;
#: 130: interrupted).
MISSION_FAILED = 3


class UserError(Exception):
    """An error caused by the user's input or environment, reported as one line."""


class ConfigError(UserError):
    """A configuration or parameter file is malformed.

    The message names the file, the key path inside it and what was expected, e.g.
    ``models/x.yaml: rigid_body.mass_kg: expected a positive number, got -3``; it is one
    printable line of at most `MAX_MESSAGE_CHARS` (long paths and lists are elided).
    """

    def __init__(self, source: str, key: str, expected: str) -> None:
        self.source = source
        self.key = key
        self.expected = expected
        key_text = one_line(key, 80) if key else ""
        expected_text = one_line(expected)
        keep = min(len(expected_text), 40)  # the expectation keeps at least this much
        room = MAX_MESSAGE_CHARS - (len(key_text) + 2 if key else 0) - keep - 2
        parts = [one_line(source, max(room, 20))] + ([key_text] if key else [])
        budget = MAX_MESSAGE_CHARS - sum(len(p) + 2 for p in parts)
        parts.append(one_line(expected, max(budget, 20)))
        super().__init__(": ".join(parts))
