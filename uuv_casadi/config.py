"""Strict YAML -> typed dataclass loading, validated once at the boundary.

Every configuration object in the package is a frozen dataclass. `from_mapping`
fills one from a parsed YAML mapping, rejecting unknown keys, missing keys and
wrong types with a `ConfigError` that names the file and the dotted key path.
Semantic checks (positive mass, ...) live in each dataclass's ``__post_init__``
as `ValueError`s, which `from_mapping` re-raises with the key path attached.

The reader is defensive: a regular UTF-8 file of at most `MAX_FILE_BYTES`, parsed with a
nesting limit, a cap on alias expansion and no duplicate keys; every number finite. A file's
top-level ``schema:`` (its version, `SCHEMA_VERSION` today) is read here and left out of the
mapping; `uuv_casadi.migrations` brings an older form up to date. An unknown key's message
names the closest allowed keys and lists every one.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import math
import os
import reprlib
import stat
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from uuv_casadi.errors import ConfigError

T = TypeVar("T")

MAX_FILE_BYTES = 1_000_000
MAX_DEPTH = 40  # nested mappings / lists
MAX_EXPANDED_NODES = 100_000  # YAML nodes after alias expansion (against "billion laughs")
#: No number in any parameter file is physical beyond this magnitude, or nonzero below the
#: smallest one (per-key ranges in the dataclasses are tighter).
MAX_MAGNITUDE = 1e12
MIN_MAGNITUDE = 1e-100
#: The top-level key a configuration file states its schema version with (``schema: 2``),
#: the version this package writes and reads, and the one a file without the key is read
#: as: any form written before versioning (docs/scenarios.md "Migrating files").
SCHEMA_KEY = "schema"
SCHEMA_VERSION = 2
UNVERSIONED = 1
#: An unknown key's message lists every allowed key, the closest ones first.
CLOSEST_MATCHES = 3
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlist, _REPR.maxdict = 2, 30, 30, 4, 4


class FieldError(ValueError):
    """Raised by a dataclass's ``__post_init__`` to reject one of its fields."""

    def __init__(self, field: str, expected: str) -> None:
        self.field = field
        super().__init__(expected)


def require(condition: bool, field: str, expected: str) -> None:
    """Raise `FieldError` for `field` unless `condition` holds."""
    if not condition:
        raise FieldError(field, expected)


class _Limit(yaml.YAMLError):
    """A structural limit of the strict loader was exceeded."""

    def __init__(self, problem: str, mark: yaml.Mark | None) -> None:
        super().__init__(problem)
        self.problem, self.problem_mark = problem, mark


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader with a nesting limit, an alias-expansion cap and no duplicate keys."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Limit(f"nested deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_object(self, node: Any, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep=deep)
        except (yaml.YAMLError, RecursionError, MemoryError):
            raise
        except Exception as exc:  # PyYAML's constructors raise anything on a bad tagged value
            value = _describe(node.value) if isinstance(node, yaml.ScalarNode) else "a value"
            tag = node.tag.rsplit(":", 1)[-1]
            problem = f"{value} is not a valid {tag} ({type(exc).__name__})"
            raise _Limit(problem, node.start_mark) from None

    def get_single_node(self) -> Any:
        node = super().get_single_node()
        if node is not None and _expanded_size(node) > MAX_EXPANDED_NODES:
            raise _Limit(f"aliases expand to more than {MAX_EXPANDED_NODES} nodes", node.start_mark)
        return node

    def construct_mapping(self, node: Any, deep: bool = False) -> dict:
        if isinstance(node, yaml.MappingNode):
            seen: set = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:
                    continue  # an unhashable key: the constructor reports it
                if duplicate:
                    raise _Limit(f"duplicate key {_describe(key)}", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


def _expanded_size(root: Any) -> int:
    """Number of nodes of the document with every alias expanded (memoised, iterative);
    raises `_Limit` for a recursive alias (a node that contains itself)."""
    size: dict[int, int] = {}
    open_nodes: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        if id(node) in size:
            continue
        if not done and id(node) in open_nodes:  # an ancestor of itself
            raise _Limit("recursive alias (a node that contains itself)", node.start_mark)
        if isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        else:
            size[id(node)] = 1
            continue
        if done:
            size[id(node)] = min(1 + sum(size[id(c)] for c in children), MAX_EXPANDED_NODES + 1)
            open_nodes.discard(id(node))
        else:
            open_nodes.add(id(node))
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in size)
    return size[id(root)]


def read_text_file(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file of at most `max_bytes` (never blocks on a FIFO,
    never reads a device without bound); every failure is a one-line `ConfigError`."""
    source = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ConfigError(source, "", f"cannot read file ({reason})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(source, "", "expected a regular file")
        if info.st_size > max_bytes:
            raise ConfigError(source, "", f"file larger than {max_bytes} bytes")
        chunks, total = [], 0
        while total <= max_bytes:
            chunk = os.read(fd, max_bytes + 1 - total)
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise ConfigError(source, "", f"cannot read file ({exc.strerror})") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > max_bytes:
        raise ConfigError(source, "", f"file larger than {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(source, f"byte {exc.start}", "expected UTF-8 text") from None


def require_range(value: float, field: str, lo: float, hi: float, unit: str = "") -> None:
    """Raise `FieldError` for `field` unless lo <= value <= hi (a physical range)."""
    if not lo <= value <= hi:
        raise FieldError(field, f"expected {lo:g} <= {field} <= {hi:g}{unit}, got {value:g}")


def require_tagged_block(config: Any, kinds: type[enum.Enum]) -> None:
    """A tagged block: `config.kind` (one of `kinds`, coerced in place) names which of its
    optional fields, one per kind and named by its value, is given; that one must be, and
    no other (`FieldError` naming the field)."""
    kind = kinds(config.kind)
    object.__setattr__(config, "kind", kind)
    require(getattr(config, kind.value) is not None, kind.value, f"missing for kind {kind.value!r}")
    for other in kinds:
        if other is not kind:
            require(
                getattr(config, other.value) is None,
                other.value,
                f"not used with kind {kind.value!r}; remove",
            )


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Parse a YAML file whose top level is a mapping (see the module docstring); its
    `SCHEMA_KEY` is checked and left out (`read_config`)."""
    return read_config(path)[0]


def read_config(path: str | Path) -> tuple[dict[str, Any], int]:
    """A configuration file's mapping without its ``schema:`` key, and the schema version
    it states (`UNVERSIONED` when it states none). The load hook: `uuv_casadi.migrations`
    reads every scenario, vehicle and mother-ship file through here and brings an older
    form up to `SCHEMA_VERSION`."""
    source = str(path)
    return split_schema(parse_yaml(read_text_file(path), source), source)


def split_schema(data: dict[str, Any], source: str) -> tuple[dict[str, Any], int]:
    """`data` without its `SCHEMA_KEY` (removed in place) and the version it states."""
    version = data.pop(SCHEMA_KEY, UNVERSIONED)
    if (
        not isinstance(version, int)
        or isinstance(version, bool)
        or not (UNVERSIONED <= version <= SCHEMA_VERSION)
    ):
        raise ConfigError(
            source, SCHEMA_KEY,
            f"expected a schema version {UNVERSIONED}..{SCHEMA_VERSION} (this uuv-casadi "
            f"reads files up to schema {SCHEMA_VERSION}; a newer one wrote this file?), "
            f"got {_describe(version)}",
        )  # fmt: skip
    return data, version


def parse_yaml(text: str, source: str) -> dict[str, Any]:
    """Parse YAML `text` (the contents of `source`) whose top level is a mapping, strictly
    (see the module docstring); every failure is a one-line `ConfigError`."""
    loader = None
    try:
        loader = _StrictLoader(text)  # the reader rejects control characters here already
        data = loader.get_single_data()
    except yaml.reader.ReaderError as exc:  # a control character, with its offset
        raise ConfigError(
            source, f"character {exc.position}", f"malformed YAML ({exc.reason})"
        ) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "parse"
        problem = getattr(exc, "problem", None) or getattr(exc, "reason", None) or exc
        raise ConfigError(source, where, f"malformed YAML ({problem})") from None
    except (RecursionError, MemoryError):
        raise ConfigError(source, "parse", "too deeply nested or too large to parse") from None
    except Exception as exc:  # a scalar its tag cannot build (PyYAML raises anything here)
        reason = f"a value its tag cannot build: {type(exc).__name__}"
        raise ConfigError(source, "parse", f"malformed YAML ({reason})") from None
    finally:
        if loader is not None:
            loader.dispose()
    if not isinstance(data, dict):
        raise ConfigError(source, "", "expected a mapping at the top level")
    return data


def from_mapping(cls: type[T], data: Any, source: str, key: str = "") -> T:
    """Build dataclass `cls` from `data`, strictly; errors name `source` and `key`."""
    return _convert(cls, data, source, key)


def _describe(value: Any) -> str:
    """A short repr of a value from a YAML file (bounded however large or shared it is)."""
    text = _REPR.repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _same_shape(tp: Any, value: Any) -> bool:
    """Whether `value` is written in the form `tp` reads (a mapping for a dataclass or a
    dict, a list for a tuple, a number, a string), whatever its content."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) or origin is dict:
        return isinstance(value, dict)
    if origin is tuple:
        return isinstance(value, list | tuple)
    if tp in (float, int):
        return isinstance(value, int | float) and not isinstance(value, bool)
    return isinstance(value, str)


def _convert(tp: Any, value: Any, source: str, key: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            return _convert(inner[0], value, source, key)
        errors = []
        for candidate in inner:
            try:
                return _convert(candidate, value, source, key)
            except ConfigError as exc:
                errors.append((candidate, exc))
        shaped = [exc for candidate, exc in errors if _same_shape(candidate, value)]
        if len(shaped) == 1:  # the one form the value was written in: its own error
            raise shaped[0]
        raise ConfigError(source, key, f"expected one of {inner}, got {_describe(value)}")
    if origin is typing.Literal:
        if value not in args:
            choices = ", ".join(repr(a) for a in args)
            raise ConfigError(source, key, f"expected one of {choices}, got {_describe(value)}")
        return value
    if dataclasses.is_dataclass(tp):
        return _convert_dataclass(tp, value, source, key)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            choices = ", ".join(repr(m.value) for m in tp)
            raise ConfigError(
                source, key, f"expected one of {choices}, got {_describe(value)}"
            ) from None
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(source, key, f"expected a list, got {_describe(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, source, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(
                source, key, f"expected a list of {len(args)} values, got {len(value)}"
            )
        return tuple(
            _convert(a, v, source, f"{key}[{i}]")
            for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(source, key, f"expected a mapping, got {_describe(value)}")
        return {
            _dict_key(args[0], k, source, f"{key}.{k}" if key else str(k)): _convert(
                args[1], v, source, f"{key}.{k}" if key else str(k)
            )
            for k, v in value.items()
        }
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(source, key, f"expected a number, got {_describe(value)}")
        try:
            number = float(value)
        except OverflowError:
            raise ConfigError(source, key, "expected a finite number, got a huge integer") from None
        if not math.isfinite(number):
            raise ConfigError(source, key, f"expected a finite number, got {number}")
        if abs(number) > MAX_MAGNITUDE or 0 < abs(number) < MIN_MAGNITUDE:
            raise ConfigError(
                source, key, f"expected 0 or a magnitude in [1e-100, 1e12], got {number:g}"
            )
        return number
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, key, f"expected an integer, got {_describe(value)}")
        if abs(value) > MAX_MAGNITUDE:
            raise ConfigError(
                source, key, f"expected an integer of magnitude <= 1e12, got {_describe(value)}"
            )
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, key, f"expected true or false, got {_describe(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(source, key, f"expected a string, got {_describe(value)}")
        return value
    raise TypeError(f"unsupported field type {tp!r} at {key}")  # a programming error


def unknown_key_message(name: str, allowed: typing.Iterable[str]) -> str:
    """``unknown key (did you mean 'b'? allowed: a, b, c)``: the closest matches of `name`
    (difflib, at most `CLOSEST_MATCHES`) and every allowed key, whole."""
    keys = sorted(allowed)
    close = difflib.get_close_matches(name, keys, n=CLOSEST_MATCHES, cutoff=0.6)
    hint = f"did you mean {' or '.join(repr(k) for k in close)}? " if close else ""
    return f"unknown key ({hint}allowed: {', '.join(keys)})"


def _dict_key(tp: Any, value: Any, source: str, key: str) -> Any:
    """A mapping's key: a string, or a member of an enum (an unknown one is a ConfigError)."""
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            choices = ", ".join(repr(m.value) for m in tp)
            raise ConfigError(source, key, f"unknown key (expected one of {choices})") from None
    return str(value)


def _convert_dataclass(cls: Any, value: Any, source: str, key: str) -> Any:
    if not isinstance(value, dict):
        raise ConfigError(source, key, f"expected a mapping, got {_describe(value)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(value) - set(fields), key=str)
    if unknown:
        name = _describe(unknown[0]) if not isinstance(unknown[0], str) else unknown[0]
        bad = f"{key}.{name}" if key else name
        raise ConfigError(source, bad, unknown_key_message(name, fields))
    kwargs = {}
    for name, field in fields.items():
        sub = f"{key}.{name}" if key else name
        if name not in value:
            no_default = field.default is dataclasses.MISSING
            if no_default and field.default_factory is dataclasses.MISSING:
                raise ConfigError(source, sub, "missing required key")
            continue
        kwargs[name] = _convert(hints[name], value[name], source, sub)
    try:
        return cls(**kwargs)
    except FieldError as exc:
        raise ConfigError(source, f"{key}.{exc.field}" if key else exc.field, str(exc)) from None
    except ValueError as exc:
        raise ConfigError(source, key or "(top level)", str(exc)) from None
