"""A configuration file written out in today's form: ``uuv-casadi migrate``.

The file's old forms (`migrations`) are changed in its text line by line, so its comments
and layout stay, and ``schema:`` is stated; the rewrite is kept only if it parses to exactly
the migrated mapping. Where a change is not line-based (a flow-style ``{...}`` mapping
around it), the migrated mapping is written out whole instead, its comments lost, and the
result says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from uuv_casadi.config import (
    SCHEMA_KEY,
    SCHEMA_VERSION,
    parse_yaml,
    read_text_file,
    split_schema,
)
from uuv_casadi.errors import ConfigError
from uuv_casadi.migrations import Change, FileKind, Migrated, migrate_mapping
from uuv_casadi.yaml_lines import (
    LineEdit,
    NotLineBased,
    apply_edits,
    block_root,
    first_key_line,
    has_key,
    pair_span,
)


def guess_kind(data: dict[str, Any]) -> FileKind:
    """The kind of a file by its top-level keys: a vehicle has ``rigid_body``, a mother
    ship a ``fork``; anything else is read as a scenario (`uuv-casadi migrate --kind`)."""
    if "rigid_body" in data:
        return FileKind.VEHICLE
    if "fork" in data:
        return FileKind.MOTHERSHIP
    return FileKind.SCENARIO


@dataclass(frozen=True)
class MigratedFile:
    """A file's text at the current schema; `changes` made; `comments_kept`: rewritten
    line by line (else the migrated mapping dumped, its comments lost)."""

    text: str
    changes: tuple[Change, ...]
    comments_kept: bool


def migrate_file(path: str | Path, kind: FileKind | None = None) -> MigratedFile:
    """`path`'s text at the current schema (``schema:`` stated), its kind `guess_kind`'s
    unless given. The line-based rewrite is kept only if it parses to exactly the migrated
    mapping; whatever schema the file states, its old forms are rewritten."""
    source = str(path)
    text = read_text_file(path)
    text = text if text.endswith("\n") else text + "\n"
    data, _ = split_schema(parse_yaml(text, source), source)
    migrated = migrate_mapping(data, kind or guess_kind(data), Path(path))
    try:
        rewritten = _rewrite(text, migrated)
        again, version = split_schema(parse_yaml(rewritten, source), source)
        if again != migrated.mapping or version != SCHEMA_VERSION:
            raise NotLineBased
    except (NotLineBased, ConfigError):
        header = (
            f"# rewritten to schema {SCHEMA_VERSION} by `uuv-casadi migrate` (the original's "
            "comments are not kept)\n"
        )
        body = yaml.safe_dump(
            {SCHEMA_KEY: SCHEMA_VERSION, **migrated.mapping},
            sort_keys=False, default_flow_style=None, allow_unicode=True, width=100,
        )  # fmt: skip
        return MigratedFile(header + body, migrated.changes, False)
    return MigratedFile(rewritten, migrated.changes, True)


def _rewrite(text: str, migrated: Migrated) -> str:
    """The line-based rewrite: `migrated`'s edits and the schema line, on `text`."""
    lines = text.splitlines(keepends=True)
    root = block_root(text)
    line = f"{SCHEMA_KEY}: {SCHEMA_VERSION}\n"
    if has_key(root, SCHEMA_KEY):
        edits = [LineEdit(*pair_span(root, SCHEMA_KEY, lines), (line,))]
    else:
        edits = [LineEdit(first_key_line(root), first_key_line(root), (line,))]
    for edit in migrated.edits:
        edits.extend(edit(root, lines))
    return apply_edits(lines, edits)
