"""Config fuzzing engine: mutate the shipped YAML files and classify what the loaders do.

The contract under test (``uuv_casadi.errors``): a bad configuration raises a `ConfigError`
(a `UserError`) whose message is one printable line of at most 200 characters, which the
command line prints and exits with code 2; any other exception, a longer or multi-line
message, or a load or run that never ends is a defect. A configuration that loads must also
run (here: a short simulation, on the in-process CasADi backend so no C compiler runs).

One *case* is one mutated shipped file. It is rebuilt from its id alone, so every finding
is reproducible:

* ``TARGET/MUTATOR/SEED`` -- `MUTATORS[MUTATOR]` applied to the shipped file `TARGET` with
  ``random.Random("TARGET/MUTATOR/SEED")``;
* ``special:NAME`` -- one of the fixed hostile inputs of `special_cases` (alias bomb, FIFO,
  symlink loop, ...).

`classify` runs a case and returns an `Outcome`: accepted, rejected, bad_message, crash or
hang. ``tests/test_fuzz_configs.py`` (CI, load only) and ``scripts/fuzz_configs.py`` (long
runs, worker processes, short simulations) both drive this module.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import json
import math
import os
import random
import re
import reprlib
import resource
import shutil
import signal
import tempfile
import threading
import time
import traceback
import types
import typing
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from uuv_casadi.errors import MAX_MESSAGE_CHARS, UserError
from uuv_casadi.model.derived import summary
from uuv_casadi.model.mothership import MothershipParams, load_mothership
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import ScenarioFile, load_scenario
from uuv_casadi.simulation.step_response import StepTest, StepTestConfig, load_step_test

ROOT = Path(__file__).resolve().parents[1]

#: Per-case time limits [s]: load only, and load plus a short simulation.
LOAD_TIMEOUT_S = 30.0
RUN_TIMEOUT_S = 120.0
#: Address-space limit of a worker process (a MemoryError under it is a crash).
WORKER_MEMORY_BYTES = 6 * 1024**3

_SHORT = reprlib.Repr()
_SHORT.maxstring, _SHORT.maxother, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxlevel = 40, 40, 4, 4, 3


def short_repr(value: Any) -> str:
    """A bounded repr for case descriptions (values may be 5,000 characters or 200 deep)."""
    return _SHORT.repr(value)


# --------------------------------------------------------------------------------------
# The shipped files


class Kind(str, enum.Enum):
    """What a shipped file is, which decides how a mutated copy is loaded."""

    SCENARIO = "scenario"
    STEP_TEST = "step_test"
    VEHICLE = "vehicle"
    MOTHERSHIP = "mothership"


@dataclass(frozen=True)
class Target:
    """A shipped file the fuzzer mutates."""

    name: str
    path: Path
    kind: Kind
    schema: type  # the dataclass its top-level mapping fills


@dataclass(frozen=True)
class StepTestKeys:
    """The keys configs/step_test.yaml states itself (the rest comes from its base)."""

    base: str
    step_test: StepTestConfig


TARGETS: dict[str, Target] = {
    t.name: t
    for t in (
        Target("paper_docking", ROOT / "configs/paper_docking.yaml", Kind.SCENARIO, ScenarioFile),
        Target(
            "montecarlo_table3",
            ROOT / "configs/montecarlo_table3.yaml",
            Kind.SCENARIO,
            ScenarioFile,
        ),
        Target("step_test", ROOT / "configs/step_test.yaml", Kind.STEP_TEST, StepTestKeys),
        Target("han2025_uuv", ROOT / "models/han2025_uuv.yaml", Kind.VEHICLE, VehicleParams),
        Target("mothership", ROOT / "models/mothership.yaml", Kind.MOTHERSHIP, MothershipParams),
    )
}
#: The scenario that carries a mutated vehicle or mother-ship file into `load_scenario`, and
#: its duration there: the paper's 1200 s cost 0.12 s per case in the mother-ship motion
#: check, which says nothing about the model file (and runs are cut to --run-seconds anyway).
CARRIER = "paper_docking"
CARRIER_DURATION_S = 60.0

_MODEL_LINE = re.compile(r"^(vehicle|mothership|base):[ \t]*(\S+)(.*)$", re.MULTILINE)


@functools.cache
def base_text(target: str) -> str:
    """The shipped file's text, with the model paths of a scenario made absolute so that a
    copy in a temporary folder still finds the shipped models (the fuzzer's input, read once;
    nothing of the package is cached here)."""
    spec = TARGETS[target]
    text = spec.path.read_text(encoding="utf-8")

    def absolute(match: re.Match[str]) -> str:
        resolved = (spec.path.parent / match.group(2)).resolve()
        return f"{match.group(1)}: {resolved}{match.group(3)}"

    return _MODEL_LINE.sub(absolute, text)


def with_top_level(text: str, key: str, value: str) -> str:
    """`text` with its top-level ``key:`` line replaced by ``key: value`` (YAML-quoted)."""
    line = yaml.safe_dump({key: value}, width=10**9).strip()
    pattern = re.compile(rf"^{re.escape(key)}:.*$", re.MULTILINE)
    if not pattern.search(text):
        raise ValueError(f"no top-level {key!r} line")
    return pattern.sub(lambda _: line, text, count=1)


# --------------------------------------------------------------------------------------
# Hostile values and tokens


#: Inserted at random byte positions, or in place of a value (byte-level mutators).
TOKENS: tuple[bytes, ...] = tuple(
    t if isinstance(t, bytes) else t.encode("utf-8")
    for t in (
        ".nan", ".NaN", ".inf", "-.inf", "+.inf", "1e400", "1.0e+400", "-1.0e+400",
        "1" + "0" * 400, "-" + "9" * 30, "0x1F", "0o17", "1_000", "1.0e-320", "-0.0",
        "!!python/object:os.system", "!!python/name:os.system", "!!binary AAAA",
        "!!set {a, b}", "!!float abc", "!!int 1.5", "!<tag:yaml.org,2002:str> x",
        "&a [*a, *a]", "*undefined_alias", "<<: *x", "<<: [1]", "=", "2001-12-14",
        "2001-12-14 21:59:43.10 -5", "? [a]", "%YAML 1.1\n---\n", "---\n", "\n---\n",
        "\n...\n", b"\x00", b"\xff\xfe", b"\xc3", b"\xed\xa0\x80", "\ufeff", "\u2028",
        "\r", "\x1b[31m", "\x07", "[[[[[[", "]]]", "{", "}", "- - -", "~", "null", "true",
        "False", "'", '"', "\t", ":", ": :", "#", "|", ">", "&", "*", "!", "@", "`", ",",
        "\n  ", "\n- ", "A" * 5000, "é" * 3000, "z" * 1_000_001,
        "!!bool maybe", "!!timestamp abc", "2001-02-30", "!!int abc",
    )
)  # fmt: skip

_CHARS = (
    "abcxyzT_-./ 0123456789:#&*!|>'\"%@`,[]{}?"
    "\x00\x01\x07\x08\t\n\r\x1b\x7f\x85\xa0\u2028\u2029\ufeff\ud800éλ∞😀"
)


def random_string(rng: random.Random, max_len: int = 40) -> str:
    """Random characters, control, YAML-significant and non-BMP ones included."""
    return "".join(rng.choice(_CHARS) for _ in range(rng.randint(0, max_len)))


def nested_list(depth: int) -> list:
    """[[[...]]] nested `depth` levels (past the loader's nesting limit at 200)."""
    value: list = []
    for _ in range(depth - 1):
        value = [value]
    return value


def hostile_value(rng: random.Random) -> Any:
    """A value no typed key should accept quietly (the spec's list, plus a few more)."""
    choices: list[Callable[[], Any]] = [
        lambda: math.nan,
        lambda: math.inf,
        lambda: -math.inf,
        lambda: 0,
        lambda: 0.0,
        lambda: -1,
        lambda: 1e300,
        lambda: -1e300,
        lambda: 1e-320,
        lambda: 10**400,
        lambda: -(10**20),
        lambda: 2**63,
        lambda: "",
        lambda: "x" * 5000,
        lambda: random_string(rng),
        lambda: True,
        lambda: False,
        lambda: None,
        lambda: [],
        lambda: {},
        lambda: nested_list(200),
        lambda: {1: "a", "zz": "b"},
        lambda: [math.nan, 0.0, 0.0],
        lambda: [1.0] * rng.randint(1, 7),
        lambda: "1.0",
        lambda: "t",
    ]
    return rng.choice(choices)()


#: Keys added to a random mapping (unknown ones, non-strings, a quoted merge key).
UNKNOWN_KEYS: tuple[Any, ...] = ("zz_unknown", "", "x" * 300, 1, 2.5, True, None, "<<", "\x00")


# --------------------------------------------------------------------------------------
# Key paths and the config schema

KeyPath = tuple[Any, ...]


def key_paths(data: Any, prefix: KeyPath = ()) -> Iterator[KeyPath]:
    """Every dict key and list index below `data`, as paths from the root."""
    if not isinstance(data, dict | list):
        return
    items: Any = data.items() if isinstance(data, dict) else enumerate(data)
    for key, value in items:
        path = (*prefix, key)
        yield path
        yield from key_paths(value, path)


def container_paths(data: Any, prefix: KeyPath = ()) -> Iterator[KeyPath]:
    """The paths of every mapping and list (the root included)."""
    if isinstance(data, dict | list):
        yield prefix
        items: Any = data.items() if isinstance(data, dict) else enumerate(data)
        for key, value in items:
            yield from container_paths(value, (*prefix, key))


def get_path(data: Any, path: KeyPath) -> Any:
    for key in path:
        data = data[key]
    return data


def set_path(data: Any, path: KeyPath, value: Any) -> None:
    get_path(data, path[:-1])[path[-1]] = value


def delete_path(data: Any, path: KeyPath) -> None:
    del get_path(data, path[:-1])[path[-1]]


def format_path(path: KeyPath) -> str:
    """``simulation.mothership_motion.prescribed.z`` / ``thrusters.units[0].name``."""
    text = ""
    for key in path:
        text += f"[{key}]" if isinstance(key, int) and not isinstance(key, bool) else f".{key}"
    return text.lstrip(".") or "(top level)"


def _unwrap(tp: Any, value: Any) -> Any:
    """The member of an Optional / Union annotation that matches the present `value`."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        members = [a for a in typing.get_args(tp) if a is not type(None)]
        structured = [a for a in members if dataclasses.is_dataclass(a)]
        if isinstance(value, dict) and structured:
            return structured[0]
        plain = [a for a in members if not dataclasses.is_dataclass(a)]
        return (plain or members)[0]
    return tp


def schema_type(target: str, data: Any, path: KeyPath) -> Any:
    """The annotation the loader checks at `path` of `target`'s mapping (None if unknown)."""
    tp: Any = TARGETS[target].schema
    node = data
    for key in path:
        tp = _unwrap(tp, node)
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if dataclasses.is_dataclass(tp):
            tp = typing.get_type_hints(tp).get(key) if isinstance(key, str) else None
        elif origin is tuple and isinstance(key, int):
            if len(args) == 2 and args[1] is Ellipsis:
                tp = args[0]
            else:
                tp = args[key] if key < len(args) else None
        elif origin is dict:
            tp = args[1]
        else:
            return None
        if tp is None:
            return None
        node = node[key] if isinstance(node, dict | list) else None
    return _unwrap(tp, node)


_EXPRESSION_ATOMS = ("t", "t", "t", "pi", "0", "1", "-1", "0.5", "1e308", "1e-320", "1e400", "1j",
                     "True", "'s'", "None", "x", "__import__('os')", "1" + "0" * 400)  # fmt: skip
_EXPRESSION_FUNCTIONS = ("sin", "cos", "tan", "exp", "sqrt", "radians", "abs",
                         "log", "print", "getattr", "(lambda: 1)", "t.real")  # fmt: skip
_EXPRESSION_OPERATORS = ("+", "-", "*", "/", "**", "+", "-", "*", "/", "**",
                         "//", "%", "@", "<", " and ", "|")  # fmt: skip
_EXPRESSION_OTHER = ("t if t else 1", "[t][0]", "f'{t}'", "(t, t)", "t[0]", "{t}",
                     "(x := 1)", "lambda t: t", "...", "t.__class__", "*t")  # fmt: skip


def random_expression(rng: random.Random, depth: int = 4) -> str:
    """A random expression of t: mostly the whitelisted grammar (numbers, t, pi, + - * / **,
    sin cos tan exp sqrt radians abs), sometimes something it must refuse."""
    if depth == 0 or rng.random() < 0.25:
        return rng.choice(_EXPRESSION_ATOMS)
    roll = rng.random()
    if roll < 0.45:
        op = rng.choice(_EXPRESSION_OPERATORS)
        return f"({random_expression(rng, depth - 1)}{op}{random_expression(rng, depth - 1)})"
    if roll < 0.6:
        return rng.choice(("-", "+", "~", "not ")) + random_expression(rng, depth - 1)
    if roll < 0.92:
        name = rng.choice(_EXPRESSION_FUNCTIONS)
        args = [random_expression(rng, depth - 1) for _ in range(rng.choice((1, 1, 1, 0, 2)))]
        return f"{name}({', '.join(args)})"
    return rng.choice(_EXPRESSION_OTHER)


def random_float(rng: random.Random) -> float:
    """A finite float of any scale: the loader's type check passes, its range checks decide."""
    choices: list[Callable[[], float]] = [
        lambda: 0.0,
        lambda: -0.0,
        lambda: 5e-324,
        lambda: 1e-300,
        lambda: -1e-300,
        lambda: 1e300,
        lambda: -1e300,
        lambda: 1.7976931348623157e308,
        lambda: float(rng.randint(-3, 3)),
        lambda: rng.uniform(-1e3, 1e3),
        lambda: rng.choice((-1, 1)) * 10 ** rng.uniform(-12, 12),
    ]
    return rng.choice(choices)()


def schema_value(rng: random.Random, tp: Any, key: Any = None) -> Any:
    """A value of the right YAML type for annotation `tp` but of extreme size or content
    (so it passes the type check and reaches the semantic checks and the simulation)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is bool:
        return rng.choice((True, False))
    if tp is float:
        return random_float(rng) if rng.random() < 0.85 else rng.choice((0, -1, 10**6, 2**62))
    if tp is int:
        choices = (0, -1, 1, 2, 3, 1000, 10**5, 2**31, 2**63, 2**63 + 1, -(2**63))
        return rng.choice(choices) if rng.random() < 0.7 else rng.randint(-100, 10**4)
    if tp is str:
        if key in ("x", "y", "z", "psi"):
            return random_expression(rng)
        return rng.choice(("", "x" * 5000, "t", "/", "..", "/dev/zero", random_string(rng)))
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        values = [m.value for m in tp]
        return rng.choice(values) if rng.random() < 0.7 else rng.choice(values).upper()
    if origin is typing.Literal:
        return rng.choice(args) if rng.random() < 0.7 else random_string(rng, 8)
    if origin is tuple:
        inner = args[0] if args and (len(args) == 1 or args[-1] is Ellipsis) else float
        size = rng.choice((0, 1, 2, 3, 3, 3, 4, 5, 6, 7) if args[-1] is Ellipsis else (3, 3, 2, 4))
        if args and args[-1] is not Ellipsis and rng.random() < 0.6:
            size = len(args)
        return [schema_value(rng, inner) for _ in range(size)]
    return hostile_value(rng)


# --------------------------------------------------------------------------------------
# Mutators


@dataclass(frozen=True)
class Mutation:
    """A mutated file and a one-line description of what was changed."""

    content: bytes
    detail: str


Mutator = Callable[[random.Random, str], Mutation]
MUTATORS: dict[str, Mutator] = {}
BYTE_MUTATORS: list[str] = []
STRUCTURE_MUTATORS: list[str] = []


def _mutator(family: list[str]) -> Callable[[Mutator], Mutator]:
    def register(fn: Mutator) -> Mutator:
        MUTATORS[fn.__name__] = fn
        family.append(fn.__name__)
        return fn

    return register


def _yaml_byte(rng: random.Random) -> int:
    """A random byte, biased towards the characters YAML gives a meaning to."""
    if rng.random() < 0.5:
        return rng.choice(b":-[]{}&*!|>'\"%@`#,?\n\t .0123456789e~")
    return rng.randrange(256)


@_mutator(BYTE_MUTATORS)
def flip_bytes(rng: random.Random, text: str) -> Mutation:
    """Flip a bit or overwrite a byte, 1 to 8 times at random positions."""
    data = bytearray(text.encode("utf-8"))
    where = []
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(data))
        data[i] = data[i] ^ (1 << rng.randrange(8)) if rng.random() < 0.5 else _yaml_byte(rng)
        where.append(i)
    return Mutation(bytes(data), f"changed bytes at {sorted(where)}")


@_mutator(BYTE_MUTATORS)
def insert_bytes(rng: random.Random, text: str) -> Mutation:
    """Insert 1 to 8 random bytes at random positions."""
    data = bytearray(text.encode("utf-8"))
    where = []
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(data) + 1)
        data[i:i] = bytes([_yaml_byte(rng)])
        where.append(i)
    return Mutation(bytes(data), f"inserted bytes at {sorted(where)}")


@_mutator(BYTE_MUTATORS)
def delete_bytes(rng: random.Random, text: str) -> Mutation:
    """Delete a run of 1 to 32 bytes."""
    data = text.encode("utf-8")
    i = rng.randrange(len(data))
    n = rng.randint(1, 32)
    return Mutation(data[:i] + data[i + n :], f"deleted bytes {i}..{i + n}")


@_mutator(BYTE_MUTATORS)
def insert_token(rng: random.Random, text: str) -> Mutation:
    """Insert a special token (.nan, 1e400, an alias, NUL, a tag, ...) at a random byte."""
    data = text.encode("utf-8")
    i = rng.randrange(len(data) + 1)
    token = rng.choice(TOKENS)
    return Mutation(data[:i] + token + data[i:], f"inserted {short_repr(token)} at byte {i}")


_VALUE_LINE = re.compile(r"^(\s*(?:- )?[A-Za-z_][\w]*:[ \t]+)([^#\n]*?)([ \t]*(?:#.*)?)$", re.M)


@_mutator(BYTE_MUTATORS)
def replace_value(rng: random.Random, text: str) -> Mutation:
    """Replace the value text of a random ``key: value`` line with a special token, so the
    token reaches a typed key instead of a comment."""
    lines = list(_VALUE_LINE.finditer(text))
    match = rng.choice(lines)
    token = rng.choice(TOKENS)
    head = text[: match.start(2)].encode("utf-8")
    tail = text[match.end(2) :].encode("utf-8")
    line_no = text.count("\n", 0, match.start()) + 1
    return Mutation(head + token + tail, f"line {line_no}: value -> {short_repr(token)}")


@_mutator(BYTE_MUTATORS)
def duplicate_line(rng: random.Random, text: str) -> Mutation:
    """Repeat a random line (a duplicate key, most of the time)."""
    lines = text.splitlines(keepends=True)
    i = rng.randrange(len(lines))
    lines.insert(i, lines[i])
    return Mutation("".join(lines).encode("utf-8"), f"duplicated line {i + 1}")


@_mutator(BYTE_MUTATORS)
def delete_line(rng: random.Random, text: str) -> Mutation:
    """Drop a random line."""
    lines = text.splitlines(keepends=True)
    i = rng.randrange(len(lines))
    del lines[i]
    return Mutation("".join(lines).encode("utf-8"), f"deleted line {i + 1}")


@_mutator(BYTE_MUTATORS)
def truncate(rng: random.Random, text: str) -> Mutation:
    """Cut the file at a random byte (an interrupted write)."""
    data = text.encode("utf-8")
    i = rng.randrange(len(data))
    return Mutation(data[:i], f"truncated at byte {i} of {len(data)}")


def _dump(data: Any) -> bytes:
    return yaml.safe_dump(data, sort_keys=False).encode("utf-8")


@_mutator(STRUCTURE_MUTATORS)
def set_hostile(rng: random.Random, text: str) -> Mutation:
    """Replace the value at a random key path with a hostile value (nan, 10**400, ...)."""
    data = yaml.safe_load(text)
    path = rng.choice(list(key_paths(data)))
    value = hostile_value(rng)
    set_path(data, path, value)
    return Mutation(_dump(data), f"set {format_path(path)} = {short_repr(value)}")


@_mutator(STRUCTURE_MUTATORS)
def set_schema_value(rng: random.Random, text: str) -> Mutation:
    """Replace the value at a random key path with a value of the schema's type for it but
    of extreme size (a random motion expression for x, y, z, psi)."""
    data = yaml.safe_load(text)
    path = rng.choice(list(key_paths(data)))
    target = _target_of(text)
    tp = schema_type(target, data, path) if target else None
    value = schema_value(rng, tp, path[-1]) if tp is not None else hostile_value(rng)
    set_path(data, path, value)
    return Mutation(_dump(data), f"set {format_path(path)} = {short_repr(value)}")


@_mutator(STRUCTURE_MUTATORS)
def scale_number(rng: random.Random, text: str) -> Mutation:
    """Multiply a random number by a factor from -1 to 1e9 (plausible type, odd magnitude)."""
    data = yaml.safe_load(text)
    numeric = [
        p
        for p in key_paths(data)
        if isinstance(v := get_path(data, p), int | float) and not isinstance(v, bool)
    ]
    path = rng.choice(numeric)
    old = get_path(data, path)
    factor = rng.choice((-1, 0, 1e-9, 1e-3, 0.1, 0.5, 1.5, 2, 10, 1e3, 1e6, 1e9))
    value = old * factor
    if isinstance(old, int) and value == int(value):
        value = int(value)
    set_path(data, path, value)
    return Mutation(_dump(data), f"set {format_path(path)} = {old!r} * {factor} = {value!r}")


@_mutator(STRUCTURE_MUTATORS)
def multi_edit(rng: random.Random, text: str) -> Mutation:
    """2 to 5 schema-typed or scaled values at once: settings that are each in range but
    extreme together (a day at a 1 ms tick) only show up in combination."""
    data = yaml.safe_load(text)
    target = _target_of(text)
    edits = []
    for _ in range(rng.randint(2, 5)):
        path = rng.choice(list(key_paths(data)))
        old = get_path(data, path)
        if isinstance(old, int | float) and not isinstance(old, bool) and rng.random() < 0.85:
            value = old * rng.choice((-1, 0, 1e-3, 0.1, 0.5, 0.9, 1.1, 2, 10, 100, 1e3))
            value = int(value) if isinstance(old, int) and value == int(value) else value
        else:
            tp = schema_type(target, data, path) if target else None
            value = schema_value(rng, tp, path[-1]) if tp is not None else hostile_value(rng)
        set_path(data, path, value)
        edits.append(f"{format_path(path)} = {short_repr(value)}")
    return Mutation(_dump(data), "set " + "; ".join(edits))


@_mutator(STRUCTURE_MUTATORS)
def delete_key(rng: random.Random, text: str) -> Mutation:
    """Remove a random key (or list item)."""
    data = yaml.safe_load(text)
    path = rng.choice(list(key_paths(data)))
    delete_path(data, path)
    return Mutation(_dump(data), f"deleted {format_path(path)}")


@_mutator(STRUCTURE_MUTATORS)
def add_key(rng: random.Random, text: str) -> Mutation:
    """Add an unknown (possibly non-string) key to a random mapping, or an item to a list."""
    data = yaml.safe_load(text)
    path = rng.choice(list(container_paths(data)))
    node = get_path(data, path)
    value = hostile_value(rng)
    if isinstance(node, list):
        node.append(value)
        return Mutation(_dump(data), f"appended {short_repr(value)} to {format_path(path)}")
    key = rng.choice(UNKNOWN_KEYS)
    node[key] = value
    where = format_path((*path, key))
    return Mutation(_dump(data), f"added key {short_repr(key)}: {where} = {short_repr(value)}")


def _target_of(text: str) -> str | None:
    """Which shipped file `text` is a version of (for the schema)."""
    for name in TARGETS:
        if base_text(name) == text:
            return name
    return None


# --------------------------------------------------------------------------------------
# Cases


@dataclass(frozen=True)
class Case:
    """One fuzz input: a mutated version of the shipped file `target`.

    special_vehicle names a hostile path ("fifo", "symlink_loop", ...) made in the case's
    folder and written as the scenario's ``vehicle:`` (and loaded directly). `expect` is what
    a regression test requires: "rejected", "accepted", "either" (accepted or rejected), or
    "runs" (rejected, or accepted and a short simulation runs without an error).
    """

    case_id: str
    target: str
    mutator: str
    detail: str
    content: bytes
    special_vehicle: str | None = None
    expect: str = "either"


def random_case(target: str, mutator: str, seed: int) -> Case:
    """The case ``TARGET/MUTATOR/SEED``: `mutator` on `target` with a seeded generator."""
    case_id = f"{target}/{mutator}/{seed}"
    mutation = MUTATORS[mutator](random.Random(case_id), base_text(target))
    return Case(case_id, target, mutator, mutation.detail, mutation.content)


def value_case(target: str, path: KeyPath, value: Any) -> Case:
    """`target` with the value at `path` replaced by `value` (for hypothesis-drawn values,
    which the failing example itself reproduces; the id is descriptive only)."""
    detail = f"set {format_path(path)} = {short_repr(value)}"
    content = _edited(target, path, value)
    return Case(f"{target}/value/{format_path(path)}", target, "value", detail, content)


def case_ids(count: int, seed: int) -> list[str]:
    """`count` case ids: every special case first, then random ones drawn from `seed`."""
    ids = [c.case_id for c in special_cases()][:count]
    for i in range(count - len(ids)):
        rng = random.Random(f"{seed}:{i}")
        target, mutator = rng.choice(sorted(TARGETS)), rng.choice(sorted(MUTATORS))
        ids.append(f"{target}/{mutator}/{rng.getrandbits(32)}")
    return ids


def case_from_id(case_id: str) -> Case:
    """Rebuild a case from its id (see the module docstring)."""
    if case_id.startswith("special:"):
        for case in special_cases():
            if case.case_id == case_id:
                return case
        raise KeyError(f"no special case {case_id!r}")
    target, mutator, seed = case_id.split("/")
    return random_case(target, mutator, int(seed))


def _edited(target: str, path: KeyPath, value: Any) -> bytes:
    data = yaml.safe_load(base_text(target))
    set_path(data, path, value)
    return _dump(data)


def _alias_bomb(levels: int = 9) -> str:
    """A billion-laughs flow sequence: 9 anchors, each nine aliases of the previous."""
    parts = ["&a0 [" + ", ".join(["lol"] * 9) + "]"]
    for i in range(1, levels):
        parts.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "[" + ", ".join(parts) + "]"


def _replace_line_value(target: str, key: str, value: bytes) -> bytes:
    """The shipped text with the value of the first line ``  key: ...`` replaced, verbatim."""
    text = base_text(target)
    match = re.search(rf"^(\s*{re.escape(key)}:[ \t]*)([^#\n]*?)(?=[ \t]*(?:#|$))", text, re.M)
    if match is None:
        raise ValueError(f"{target}: no {key!r} line")
    return text[: match.start(2)].encode() + value + text[match.end(2) :].encode()


SPECIAL_PATHS = ("directory", "dev_zero", "dev_urandom", "fifo", "symlink_loop", "nul_byte")


@functools.cache
def special_cases() -> tuple[Case, ...]:
    """The fixed hostile inputs (the issue's list), each with what it must give."""
    scenario, vehicle = "paper_docking", "han2025_uuv"
    motion = ("simulation", "mothership_motion", "prescribed")
    cases = [
        Case("special:alias_bomb", vehicle, "special", "rigid_body.mass_kg = 9^9 aliases",
             _replace_line_value(vehicle, "mass_kg", _alias_bomb().encode()), expect="rejected"),
        Case("special:deep_brackets", scenario, "special", "simulation.seed = 1000 x '['",
             _replace_line_value(scenario, "seed", b"[" * 1000), expect="rejected"),
        Case("special:unary_minus_999", scenario, "special", "prescribed.z = '-' * 999 + 't'",
             _edited(scenario, (*motion, "z"), "-" * 999 + "t")),
        Case("special:non_utf8", vehicle, "special", "name = b'\\xff\\xfe' (not UTF-8)",
             _replace_line_value(vehicle, "name", b"\xff\xfe\x80"), expect="rejected"),
        Case("special:expr_sqrt_mid_run", scenario, "special", "prescribed.z = 12 - sqrt(10 - t)",
             _edited(scenario, (*motion, "z"), "12 - sqrt(10 - t)"), expect="rejected"),
        Case("special:expr_exp", scenario, "special", "prescribed.x = exp(t)",
             _edited(scenario, (*motion, "x"), "exp(t)"), expect="rejected"),
        Case("special:horizon_100000", scenario, "special", "mpc.phases.short.horizon = 100000",
             _edited(scenario, ("mpc", "phases", "short", "horizon"), 100000), expect="rejected"),
        Case("special:plant_step_1e-320", scenario, "special", "simulation.plant_step_s = 1e-320",
             _edited(scenario, ("simulation", "plant_step_s"), 1e-320), expect="rejected"),
        Case("special:seed_-1", scenario, "special", "simulation.seed = -1",
             _edited(scenario, ("simulation", "seed"), -1), expect="rejected"),
        Case("special:rated_rpm_1e300", vehicle, "special", "thrusters.rated_rpm = 1e300",
             _edited(vehicle, ("thrusters", "rated_rpm"), 1e300), expect="rejected"),
        Case("special:net_buoyancy_-1000", vehicle, "special",
             "hydrostatics.net_buoyancy_N = -1000 (a heavy vehicle: valid)",
             _edited(vehicle, ("hydrostatics", "net_buoyancy_N"), -1000), expect="accepted"),
        Case("special:fine_grid_day", scenario, "special",
             "simulation.duration_s = 86400 with sensor_tick_s = plant_step_s = 0.001 (in range)",
             _edited_many(scenario, {("simulation", "duration_s"): 86400,
                                     ("simulation", "sensor_tick_s"): 0.001,
                                     ("simulation", "plant_step_s"): 0.001,
                                     ("controllers", "pid", "dt"): 0.1})),
        # Found by the fuzzer, kept as regression cases.
        Case("special:recursive_alias", vehicle, "special", "inertia_kg_m2 = &r [*r, *r]",
             _replace_line_value(vehicle, "inertia_kg_m2", b"&r [*r, *r]"), expect="rejected"),
        Case("special:control_character", vehicle, "special", "name = 'han\\x01' (raw byte 0x01)",
             _replace_line_value(vehicle, "name", b"han\x01"), expect="rejected"),
        Case("special:float_tag_abc", scenario, "special", "simulation.duration_s = !!float abc",
             _replace_line_value(scenario, "duration_s", b"!!float abc"), expect="rejected"),
        Case("special:bool_tag_maybe", scenario, "special", "estimator.gating = !!bool maybe",
             _replace_line_value(scenario, "gating", b"!!bool maybe"), expect="rejected"),
        Case("special:timestamp_tag_abc", scenario, "special", "simulation.seed = !!timestamp abc",
             _replace_line_value(scenario, "seed", b"!!timestamp abc"), expect="rejected"),
        Case("special:invalid_date", scenario, "special", "simulation.seed = 2001-02-30",
             _replace_line_value(scenario, "seed", b"2001-02-30"), expect="rejected"),
        Case("special:step_dt_1e-320", "step_test", "special", "step_test.dt = 1e-320",
             _edited("step_test", ("step_test", "dt"), 1e-320), expect="runs"),
        Case("special:step_horizon_1300", "step_test", "special",
             "step_test.horizon = 1300 (> duration_s / dt = 1200 steps)",
             _edited("step_test", ("step_test", "horizon"), 1300), expect="runs"),
        Case("special:process_noise_1e300", scenario, "special",
             "estimator.process_noise_acc = 1e300",
             _edited(scenario, ("estimator", "process_noise_acc"), 1e300), expect="runs"),
        Case("special:damping_1.8e308", vehicle, "special",
             "linear_damping.N_r = 1.7976931348623157e308",
             _edited(vehicle, ("linear_damping", "N_r"), 1.7976931348623157e308), expect="runs"),
    ]  # fmt: skip
    cases += [
        Case(f"special:empty_{name}", name, "special", "empty file", b"", expect="rejected")
        for name in TARGETS
    ]
    cases += [
        Case(f"special:vehicle_{kind}", scenario, "special", f"vehicle: <{kind}>",
             base_text(scenario).encode(), special_vehicle=kind, expect="rejected")
        for kind in SPECIAL_PATHS
    ]  # fmt: skip
    return tuple(cases)


def _edited_many(target: str, edits: dict[KeyPath, Any]) -> bytes:
    data = yaml.safe_load(base_text(target))
    for path, value in edits.items():
        set_path(data, path, value)
    return _dump(data)


def _make_special_path(kind: str, folder: Path) -> str:
    """Create the hostile path `kind` in `folder` and return it."""
    if kind == "directory":
        path = folder / "vehicle_dir.yaml"
        path.mkdir()
    elif kind == "dev_zero":
        return "/dev/zero"
    elif kind == "dev_urandom":
        return "/dev/urandom"
    elif kind == "fifo":
        path = folder / "vehicle_fifo.yaml"
        os.mkfifo(path)
    elif kind == "symlink_loop":
        path = folder / "loop_a.yaml"
        os.symlink(folder / "loop_b.yaml", path)
        os.symlink(path, folder / "loop_b.yaml")
    elif kind == "nul_byte":
        return str(folder / "vehi\x00cle.yaml")
    else:
        raise ValueError(f"unknown special path {kind!r}")
    return str(path)


# --------------------------------------------------------------------------------------
# Running a case


@dataclass(frozen=True)
class Step:
    """One loader call of a case; skipped unless the steps it `needs` were accepted."""

    name: str
    call: Callable[[dict[str, Any]], Any]
    needs: tuple[str, ...] = ()


def _load_step_test(path: Path) -> StepTest:
    """configs/step_test.yaml as the CLI loads it: its scenario, section and vehicle."""
    return load_step_test(path)


def materialize(case: Case, folder: Path) -> list[Step]:
    """Write the case's files into `folder`; return the loader calls to make, in order.

    A scenario is loaded as is; a mutated vehicle or mother-ship file is loaded directly and
    through a copy of the carrier scenario whose ``vehicle:`` / ``mothership:`` names it.
    """
    spec = TARGETS[case.target]
    path = folder / spec.path.name
    content = case.content
    steps: list[Step] = []
    if case.special_vehicle is not None:
        special = _make_special_path(case.special_vehicle, folder)
        content = with_top_level(content.decode("utf-8"), "vehicle", special).encode("utf-8")
        steps.append(Step("load_vehicle", lambda r: load_vehicle(special)))
    path.write_bytes(content)
    if spec.kind is Kind.SCENARIO:
        steps.append(Step("load_scenario", lambda r: load_scenario(path)))
    elif spec.kind is Kind.STEP_TEST:
        steps.append(Step("load_step_test", lambda r: _load_step_test(path)))
    else:
        key = spec.kind.value  # "vehicle" or "mothership": the carrier's key for the file
        carrier = folder / "carrier_scenario.yaml"
        carrier.write_text(with_top_level(_carrier_text(), key, str(path)), encoding="utf-8")
        if spec.kind is Kind.VEHICLE:
            steps.append(Step("load_vehicle", lambda r: load_vehicle(path)))
            steps.append(
                Step("vehicle_summary", lambda r: summary(r["load_vehicle"]), ("load_vehicle",))
            )
        else:
            steps.append(Step("load_mothership", lambda r: load_mothership(path)))
        steps.append(Step("load_scenario", lambda r: load_scenario(carrier)))
    return steps


@functools.cache
def _carrier_text() -> str:
    """The carrier scenario: the shipped one, its duration cut to `CARRIER_DURATION_S`."""
    text = base_text(CARRIER)
    pattern = re.compile(r"^(  duration_s:[ \t]*)([^#\n]*?)([ \t]*(?:#.*)?)$", re.MULTILINE)
    if len(pattern.findall(text)) != 1:
        raise ValueError(f"{CARRIER}: expected one simulation.duration_s line")
    return pattern.sub(lambda m: f"{m.group(1)}{CARRIER_DURATION_S:g}{m.group(3)}", text)


def _step_test_duration(config: Any, run_seconds: float) -> float:
    """min(duration, run_seconds), lengthened to the shortest run with one prediction when
    the shortening alone would leave the test without any (the file's own duration has)."""

    def predicts(duration: float) -> bool:
        steps = duration / config.dt
        return math.isfinite(steps) and round(steps) - config.horizon > 1

    short = min(config.duration_s, run_seconds)
    if predicts(config.duration_s) and not predicts(short):
        short = (config.horizon + 2) * config.dt
    return short


class RunError(Exception):
    """A run ended with failure cause "error" (the mission loop caught an exception)."""


def run_loaded(loaded: Any, run_seconds: float, out_dir: Path) -> str:
    """Simulate a loaded case for at most `run_seconds`; return a one-line result.

    A scenario flies its default controller with the MPC steps on the in-process CasADi
    backend; a step test runs `run_step_test`. Raises `RunError` for a mid-run error.
    """
    from uuv_casadi.formulation.solvers import Execution
    from uuv_casadi.reporting import run_to_dir
    from uuv_casadi.simulation.step_response import run_step_test

    if isinstance(loaded, StepTest):
        config = dataclasses.replace(
            loaded.config, duration_s=_step_test_duration(loaded.config, run_seconds)
        )
        result = run_step_test(dataclasses.replace(loaded, config=config))
        error = short_repr(result["final_pose_error"])
        return f"step test {config.duration_s:g} s, final pose error {error}"
    scenario = loaded
    settings = scenario.settings
    simulation = dataclasses.replace(
        settings.simulation, duration_s=min(settings.simulation.duration_s, run_seconds)
    )
    controllers = dataclasses.replace(settings.controllers, qlpv_backend=Execution.CASADI)
    scenario = dataclasses.replace(
        scenario,
        settings=dataclasses.replace(settings, simulation=simulation, controllers=controllers),
    )
    kind = scenario.settings.controllers.default
    _, metrics = run_to_dir(scenario, kind, out_dir, progress=False, plots=False)
    cause = metrics.get("failure_cause")
    if cause == "error":
        raise RunError(str(metrics.get("error", "(no message)")))
    return f"ran {kind.value} {simulation.duration_s:g} s: {cause or 'docked'}"


@dataclass(frozen=True)
class Outcome:
    """What a case gave.

    kind: accepted, rejected, bad_message, crash or hang; stage: the step it happened in
    (load_scenario, run, ...); detail: the message, "Type: first line" or the run's result;
    where: the innermost package frame of a crash (file:line in function).
    """

    kind: str
    stage: str
    detail: str
    where: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.kind in ("accepted", "rejected")


DEFECTS = ("crash", "hang", "bad_message")
_SEVERITY = {"accepted": 0, "rejected": 1, "bad_message": 2, "hang": 3, "crash": 3}


def message_problem(message: str) -> str | None:
    """Why `message` breaks the one-line contract, or None if it keeps it."""
    if not message:
        return "empty message"
    if "\n" in message or "\r" in message:
        return f"{message.count(chr(10)) + 1} lines"
    if len(message) > MAX_MESSAGE_CHARS:
        return f"{len(message)} > {MAX_MESSAGE_CHARS} characters"
    if not message.isprintable():
        bad = next(c for c in message if not c.isprintable())
        return f"non-printable character {bad!r}"
    return None


class CaseTimeout(BaseException):
    """Raised by SIGALRM when a case exceeds its time (a BaseException, so that no
    ``except Exception`` in the package swallows it)."""


@contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Raise `CaseTimeout` after `seconds` of wall time (SIGALRM; only in the main thread)."""
    usable = (
        seconds
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return

    def expire(signum: int, frame: Any) -> None:
        raise CaseTimeout(f"exceeded {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _first_line(exc: BaseException) -> str:
    lines = str(exc).splitlines()
    text = f"{type(exc).__name__}: {lines[0] if lines else ''}"
    return text if len(text) <= 300 else text[:297] + "..."


def _package_frame(exc: BaseException) -> str:
    """The innermost traceback frame inside uuv_casadi (else the innermost frame)."""
    frames = traceback.extract_tb(exc.__traceback__)
    inside = [f for f in frames if f"{os.sep}uuv_casadi{os.sep}" in f.filename]
    frame = (inside or frames or [None])[-1]
    if frame is None:
        return ""
    name = frame.filename
    if "uuv_casadi" in name:
        name = name[name.rindex(f"uuv_casadi{os.sep}") :]
    return f"{name}:{frame.lineno} in {frame.name}"


def _judge(stage: str, exc: BaseException) -> Outcome:
    if isinstance(exc, CaseTimeout):  # its traceback ends where the timer interrupted
        return Outcome("hang", stage, str(exc), _package_frame(exc))
    if isinstance(exc, UserError):
        problem = message_problem(str(exc))
        if problem is None:
            return Outcome("rejected", stage, str(exc))
        return Outcome("bad_message", stage, f"{problem}: {str(exc)[:300]!r}", _package_frame(exc))
    if isinstance(exc, RunError):
        return Outcome("crash", stage, f"failure_cause error: {exc}")
    return Outcome("crash", stage, _first_line(exc), _package_frame(exc))


def classify(case: Case, run_seconds: float | None, timeout_s: float | None = None) -> Outcome:
    """Load `case` (every step) and, when it loads and `run_seconds` is set, simulate it.

    The worst step decides (crash/hang > bad_message > rejected > accepted). `timeout_s`
    defaults to `LOAD_TIMEOUT_S` or, with a run, `RUN_TIMEOUT_S`.
    """
    if timeout_s is None:
        timeout_s = RUN_TIMEOUT_S if run_seconds else LOAD_TIMEOUT_S
    start = time.monotonic()
    folder = Path(tempfile.mkdtemp(prefix="uuv-fuzz-"))
    stage = "materialize"
    outcome = Outcome("accepted", "", "")
    try:
        with time_limit(timeout_s):
            try:
                steps = materialize(case, folder)
                results: dict[str, Any] = {}
                for step in steps:
                    if not all(n in results for n in step.needs):
                        continue
                    stage = step.name
                    try:
                        results[step.name] = step.call(results)
                    except (KeyboardInterrupt, SystemExit):
                        raise
                    except BaseException as exc:  # anything else is judged
                        judged = _judge(stage, exc)
                        if _SEVERITY[judged.kind] > _SEVERITY[outcome.kind]:
                            outcome = judged
                        if judged.kind == "hang":
                            break
                if outcome.kind == "accepted":
                    loaded = results[steps[-1].name]
                    outcome = Outcome("accepted", "load", "loaded")
                    if run_seconds:
                        stage = "run"
                        detail = run_loaded(loaded, run_seconds, folder / "run")
                        outcome = Outcome("accepted", "run", detail)
            except (KeyboardInterrupt, SystemExit):
                raise
            except BaseException as exc:  # the run, or the timer at a seam
                outcome = _judge(stage, exc)
    except CaseTimeout as exc:  # fired between the inner handler and leaving time_limit
        outcome = _judge(stage, exc)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return dataclasses.replace(outcome, seconds=round(time.monotonic() - start, 3))


def replay(case: Case, run_seconds: float | None) -> str:
    """Run `case` in this process without catching anything (a full traceback), keeping
    its folder; return what happened. For ``scripts/fuzz_configs.py --replay``."""
    folder = Path(tempfile.mkdtemp(prefix=f"uuv-fuzz-replay-{case.case_id.replace('/', '_')}-"))
    print(f"case {case.case_id}: {case.detail}\nfiles in {folder}")
    results: dict[str, Any] = {}
    steps = materialize(case, folder)
    for step in steps:
        if all(n in results for n in step.needs):
            print(f"-- {step.name}")
            results[step.name] = step.call(results)
    if not run_seconds:
        return "accepted (loaded)"
    return run_loaded(results[steps[-1].name], run_seconds, folder / "run")


def limit_memory(max_bytes: int = WORKER_MEMORY_BYTES) -> None:
    """Cap this process's address space for good (a worker process); a MemoryError under
    the cap is a crash instead of the machine running out of memory."""
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        max_bytes = min(max_bytes, hard)
    resource.setrlimit(resource.RLIMIT_AS, (max_bytes, hard))


@contextmanager
def memory_limit(max_bytes: int = WORKER_MEMORY_BYTES) -> Iterator[None]:
    """`limit_memory` for a while, then the previous limit (for the pytest process)."""
    previous = resource.getrlimit(resource.RLIMIT_AS)
    limit_memory(max_bytes)
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, previous)


def describe(case: Case, outcome: Outcome) -> str:
    """A one-paragraph report of a case and its outcome (for assertion messages)."""
    return json.dumps(
        {"case": case.case_id, "mutation": case.detail, **dataclasses.asdict(outcome)},
        ensure_ascii=True,
    )
