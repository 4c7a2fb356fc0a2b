"""Strict YAML -> typed dataclass loading, validated once at the boundary.

Every configuration object in the package is a frozen dataclass. `from_mapping`
fills one from a parsed YAML mapping, rejecting unknown keys, missing keys and
wrong types with a `ConfigError` that names the file and the dotted key path.
Semantic checks (positive mass, ...) live in each dataclass's ``__post_init__``
as `ValueError`s, which `from_mapping` re-raises with the key path attached.
"""

from __future__ import annotations

import dataclasses
import enum
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from uuv_casadi.errors import ConfigError

T = TypeVar("T")


class FieldError(ValueError):
    """Raised by a dataclass's ``__post_init__`` to reject one of its fields."""

    def __init__(self, field: str, expected: str) -> None:
        self.field = field
        super().__init__(expected)


def require(condition: bool, field: str, expected: str) -> None:
    """Raise `FieldError` for `field` unless `condition` holds."""
    if not condition:
        raise FieldError(field, expected)


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Parse a YAML file whose top level is a mapping."""
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(source, "", f"cannot read file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "parse"
        raise ConfigError(
            source, where, f"malformed YAML ({getattr(exc, 'problem', exc)})"
        ) from None
    if not isinstance(data, dict):
        raise ConfigError(source, "", "expected a mapping at the top level")
    return data


def from_mapping(cls: type[T], data: Any, source: str, key: str = "") -> T:
    """Build dataclass `cls` from `data`, strictly; errors name `source` and `key`."""
    return _convert(cls, data, source, key)


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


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
        for candidate in inner:
            try:
                return _convert(candidate, value, source, key)
            except ConfigError:
                continue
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
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, key, f"expected an integer, got {_describe(value)}")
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
    unknown = sorted(set(value) - set(fields))
    if unknown:
        bad = f"{key}.{unknown[0]}" if key else str(unknown[0])
        raise ConfigError(source, bad, f"unknown key (allowed: {', '.join(sorted(fields))})")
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
