"""Older configuration files read as today's: the schema version and its migrations.

A scenario, vehicle or mother-ship file states its schema version at its top level
(``schema: 2``, `config.SCHEMA_VERSION`); a file without one is schema 1, any form written
before versioning. Every key renamed or removed since the first release (2026-12-14):

- schema 2 (2026-12-18): a phase's ``output_weights`` and ``move_weight`` (``mpc.phases.*``,
  ``controllers.mpc.phases.*``) are its ``weights: {kind: raw, raw: {outputs, move}}``
  (in a file of that form without a base, one left out is stated as its old default);
- schema 2 (2026-12-18): a step-test file is a scenario. The old form (``vehicle:`` and
  ``step_test:``, no scenario) reads as a layer over the paper scenario beside it (``base:
  paper_docking.yaml``: the old test's series discretisation and plant step), with the
  section's former defaults stated (``start_m: [0, 0, 9]``, ``step_m: [3, 3, 1.5]`` [m]).

Vehicle and mother-ship files have had no key renamed or removed. A schema-1 file with an
old key is read as its replacement, with one `ConfigDeprecationWarning` line per change
(the command line prints it as ``warning: ...``); a file stating ``schema: 2`` with one is
refused, naming the replacement. Each change also says how to make it in the file's text,
line by line (`rewrite.migrate_file`, ``uuv-casadi migrate``).
"""

from __future__ import annotations

import copy
import enum
import functools
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from uuv_casadi.config import read_config
from uuv_casadi.errors import ConfigError
from uuv_casadi.yaml_lines import (
    LineEdit,
    NotLineBased,
    block_mapping,
    first_key_line,
    pair_span,
)

#: The schema that brought the weights block and step-test files as scenarios (2026-12-18).
SCHEMA_2 = 2
#: The scenario an old-form step-test file is read over (beside it, as shipped).
STEP_TEST_BASE = "paper_docking.yaml"
_STEP_TEST_DEFAULTS = {"start_m": [0.0, 0.0, 9.0], "step_m": [3.0, 3.0, 1.5]}
_WEIGHT_KEYS = {"output_weights": "outputs", "move_weight": "move"}
#: A phase's weights when a file of their form left them out (PhaseSpec's, until schema 2).
_OLD_DEFAULTS = {"output_weights": [1.0, 1.0, 1.0, 10.0, 50.0], "move_weight": 0.0007}
_MPC_BLOCKS = (("mpc",), ("controllers", "mpc"))


class FileKind(str, enum.Enum):
    """Which kind of file a mapping is (scenario covers campaign and step-test files)."""

    SCENARIO = "scenario"
    VEHICLE = "vehicle"
    MOTHERSHIP = "mothership"


class ConfigDeprecationWarning(FutureWarning):
    """An old key read as its replacement; the message is one line naming both."""


@dataclass(frozen=True)
class Change:
    """One old form found in a file: its dotted `key`, what replaces it (`replacement`, a
    phrase: "renamed to ...") and the schema `version` that replaced it."""

    key: str
    replacement: str
    version: int


_TextEdit = Callable[[yaml.MappingNode, list[str]], list[LineEdit]]


@dataclass(frozen=True)
class Migrated:
    """A file's mapping at the current schema (without ``schema:``), the changes made."""

    mapping: dict[str, Any]
    changes: tuple[Change, ...]
    edits: tuple[_TextEdit, ...] = ()


def load_config(path: str | Path, kind: FileKind) -> dict[str, Any]:
    """The load hook: `path`'s mapping at the current schema. An old key is read as its
    replacement with one `ConfigDeprecationWarning`, in a file of a schema older than the
    one that replaced it; in a file that states that schema or a later one it is a
    `ConfigError` naming the replacement."""
    data, version = read_config(path)
    migrated = migrate_mapping(data, kind, Path(path))
    source = str(path)
    for change in migrated.changes:
        if version >= change.version:
            raise ConfigError(
                source, change.key,
                f"{change.replacement} in schema {change.version}, which this file states; "
                f"write that (`uuv-casadi migrate {source} --in-place` rewrites the file)",
            )  # fmt: skip
    for change in migrated.changes:
        warnings.warn(
            f"{source}: {change.key}: {change.replacement} in schema {change.version}; "
            f"read as such (`uuv-casadi migrate {source} --in-place` rewrites the file)",
            ConfigDeprecationWarning,
            stacklevel=2,
        )
    return migrated.mapping


def migrate_mapping(data: dict[str, Any], kind: FileKind, path: Path) -> Migrated:
    """`data` (one file's mapping, not laid over its base) at the current schema: a copy
    with every old form of `kind` replaced (module docstring)."""
    if kind is not FileKind.SCENARIO:
        return Migrated(data, ())
    data = copy.deepcopy(data)
    changes: list[Change] = []
    edits: list[_TextEdit] = []
    for step in (_weights, _step_test_form):
        data = step(data, path, changes, edits)
    return Migrated(data, tuple(changes), tuple(edits))


def _get(data: Any, keys: tuple[str, ...]) -> Any:
    for key in keys:
        data = data.get(key) if isinstance(data, dict) else None
    return data


def _weights(
    data: dict[str, Any], path: Path, changes: list[Change], edits: list[_TextEdit]
) -> dict[str, Any]:
    """A phase's ``output_weights`` / ``move_weight`` -> ``weights: {kind: raw, raw: ...}``.
    In a file of that form (an old key in any phase) without a base, a phase's weight left
    out was `_OLD_DEFAULTS`' (the paper's): it is stated (over a base, the base's applies)."""
    sites = []
    for block in _MPC_BLOCKS:
        phases = _get(data, (*block, "phases"))
        for name, spec in phases.items() if isinstance(phases, dict) else ():
            if isinstance(spec, dict):
                sites.append(((*block, "phases", str(name)), spec))
    if not any(k in spec for _, spec in sites for k in _WEIGHT_KEYS):
        return data
    for keys, spec in sites:
        old = [k for k in _WEIGHT_KEYS if k in spec]
        where = ".".join(keys)
        if old and "weights" in spec:
            raise ConfigError(
                str(path), f"{where}.{old[0]}",
                f"renamed to {where}.weights.raw.{_WEIGHT_KEYS[old[0]]} in schema "
                f"{SCHEMA_2}, and the phase states weights too: keep one",
            )  # fmt: skip
        left_out = [] if "base" in data else [k for k in _WEIGHT_KEYS if k not in spec]
        if not old and ("weights" in spec or not left_out):
            continue
        raw = {_WEIGHT_KEYS[k]: spec[k] for k in old}
        raw.update({_WEIGHT_KEYS[k]: copy.deepcopy(_OLD_DEFAULTS[k]) for k in left_out})
        items = list(spec.items())
        at = min((i for i, (k, _) in enumerate(items) if k in old), default=len(items))
        items = [item for item in items if item[0] not in old]
        items.insert(at, ("weights", {"kind": "raw", "raw": raw}))
        spec.clear()
        spec.update(items)
        for k in old:
            new = f"{where}.weights.raw.{_WEIGHT_KEYS[k]}"
            changes.append(
                Change(f"{where}.{k}", f"renamed to {new} (weights.kind: raw)", SCHEMA_2)
            )
        for k in left_out:
            new = f"{where}.weights.raw.{_WEIGHT_KEYS[k]}"
            was = f"left out, its default until then ({_OLD_DEFAULTS[k]})"
            changes.append(Change(f"{where}.{k}", f"{was}: stated as {new}", SCHEMA_2))
        edits.append(functools.partial(_regroup, keys, old, left_out))
    return data


def _regroup(
    keys: tuple[str, ...],
    old: list[str],
    left_out: list[str],
    root: yaml.MappingNode,
    lines: list[str],
) -> list[LineEdit]:
    """The old weight keys' lines moved into a ``weights:`` block where the first was (at
    the phase's end when it had none), the left-out ones stated as their old defaults."""
    phase = block_mapping(root, keys)
    spans = sorted((*pair_span(phase, k, lines), k) for k in old)
    last = pair_span(phase, phase.value[-1][0].value, lines)
    first_line = lines[spans[0][0] if spans else last[0]]
    indent = " " * (len(first_line) - len(first_line.lstrip()))
    block = [f"{indent}weights:\n", f"{indent}  kind: raw\n", f"{indent}  raw:\n"]
    for start, end, name in spans:
        first = lines[start].lstrip()[len(name) :]
        if not first.lstrip().startswith(":"):
            raise NotLineBased  # a quoted key
        block.append(f"{indent}    {_WEIGHT_KEYS[name]}{first}")
        block.extend(f"    {line}" if line.strip() else line for line in lines[start + 1 : end])
    for name in left_out:
        value = _OLD_DEFAULTS[name]
        block.append(f"{indent}    {_WEIGHT_KEYS[name]}: {value}   # the default before schema 2\n")
    if not spans:
        return [LineEdit(last[1], last[1], tuple(block))]
    edits = [LineEdit(spans[0][0], spans[0][1], tuple(block))]
    return edits + [LineEdit(start, end, ()) for start, end, _ in spans[1:]]


def _step_test_form(
    data: dict[str, Any], path: Path, changes: list[Change], edits: list[_TextEdit]
) -> dict[str, Any]:
    """The step-test form without a scenario -> a layer over the paper scenario beside it."""
    if "step_test" not in data or "mpc" in data or "base" in data:
        return data
    if not (path.parent / STEP_TEST_BASE).is_file():
        raise ConfigError(
            str(path), "step_test",
            f"a step-test file is a scenario since schema {SCHEMA_2}: add `base: "
            f"<scenario>` (its vehicle and short phase are tested; the shipped "
            f"configs/{STEP_TEST_BASE}, which `uuv-casadi examples DIR` writes, is the old "
            "form's)",
        )  # fmt: skip
    changes.append(Change("step_test", f"became a scenario (base: {STEP_TEST_BASE})", SCHEMA_2))
    section = data["step_test"]
    stated: dict[str, Any] = {}
    if isinstance(section, dict):
        stated = {k: v for k, v in _STEP_TEST_DEFAULTS.items() if k not in section}
        section.update(stated)
        for name, value in stated.items():
            changes.append(
                Change(
                    f"step_test.{name}", f"became required (its old default {value} m)", SCHEMA_2
                )
            )
    edits.append(functools.partial(_step_test_lines, stated))
    return {"base": STEP_TEST_BASE, **data}


def _step_test_lines(
    stated: dict[str, Any], root: yaml.MappingNode, lines: list[str]
) -> list[LineEdit]:
    """The base line before the first key; the stated defaults first in ``step_test:``."""
    at = first_key_line(root)
    edits = [LineEdit(at, at, (f"base: {STEP_TEST_BASE}   # the scenario the test flies\n",))]
    if stated:
        section = block_mapping(root, ("step_test",))
        first = section.value[0][0].start_mark
        indent = " " * first.column
        added = tuple(
            f"{indent}{k}: {v}   # the default before schema 2\n" for k, v in stated.items()
        )
        edits.append(LineEdit(first.line, first.line, added))
    return edits
