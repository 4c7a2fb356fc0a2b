"""Scenario files that start from another: ``base: ../paper_docking.yaml``.

A scenario may name one base file (its path relative to the scenario). The base is loaded
first (it may have a base of its own) and the scenario's keys are laid over it: mappings
merge key by key, anything else (numbers, strings, lists, null) replaces the base's value,
so ``prescribed: null`` removes a block the base gives. A mapping that names a different
``kind`` than the base's (``weights: {kind: bryson}`` over ``{kind: raw, raw: ...}``)
replaces it whole: the base's blocks belong to the other kind. The base's `vehicle` and
`mothership` paths keep pointing at the base's files. The merged mapping is then validated
like any scenario, so an unknown key is an error whichever file it came from.

Numbers that belong to the base's vehicle do not follow a layer onto another vehicle
(docs/vehicles.md §2-3): when a layer names a different vehicle file (another path whose
bytes differ) and does not restate them, a phase's raw MPC weights become Bryson's rule
(``weights: {kind: bryson}``, the default) and the PID's stated gains and force limits
become ``vehicle`` (derived from this vehicle), each with a note (`Layered.notes`).
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uuv_casadi.controller.pid import AXES
from uuv_casadi.errors import ConfigError
from uuv_casadi.migrations import FileKind, load_config

MAX_BASE_CHAIN = 8  # a scenario, its base, the base's base, ...
_PATH_KEYS = ("vehicle", "mothership")  # file paths, relative to the file that names them
_MPC_BLOCKS = (("mpc",), ("controllers", "mpc"))  # blocks with per-phase weights
_PID = ("controllers", "pid")


@dataclass(frozen=True)
class Layered:
    """A scenario's merged mapping and one note per group of the base's per-vehicle
    numbers replaced by the ones that follow the layer's vehicle (module docstring)."""

    mapping: dict[str, Any]
    notes: tuple[str, ...] = ()


def scenario_mapping(path: str | Path) -> dict[str, Any]:
    """The scenario file's mapping with its bases laid under it (see the module docstring)."""
    return layered_scenario(path).mapping


def layered_scenario(path: str | Path) -> Layered:
    """The merged mapping and the notes of `scenario_mapping` (see the module docstring)."""
    return _layered(Path(path), ())


def _layered(path: Path, chain: tuple[Path, ...]) -> Layered:
    data = load_config(path, FileKind.SCENARIO)  # an older schema's keys read as today's
    if "base" not in data:
        return Layered(data)
    source, base = str(path), data.pop("base")
    if not isinstance(base, str) or not base.strip():
        raise ConfigError(source, "base", "expected the path of a scenario file (relative)")
    base_path = path.parent / base
    try:
        identity = base_path.resolve()
        exists = base_path.is_file()
    except (OSError, RuntimeError, ValueError) as exc:
        raise ConfigError(source, "base", f"cannot resolve the path ({exc})") from None
    if not exists:
        raise ConfigError(source, "base", f"expected an existing scenario file, got {base!r}")
    if identity in chain or identity == path.resolve():
        raise ConfigError(source, "base", f"expected no cycle; {base!r} has this file as a base")
    if len(chain) + 1 >= MAX_BASE_CHAIN:
        raise ConfigError(source, "base", f"expected at most {MAX_BASE_CHAIN} files in a chain")
    layered = _layered(base_path, (*chain, path.resolve()))
    under, notes = layered.mapping, layered.notes
    for key in _PATH_KEYS:
        if isinstance(under.get(key), str):
            under[key] = os.path.relpath(base_path.parent / under[key], path.parent)
    if _other_vehicle(path.parent, under.get("vehicle"), data.get("vehicle")):
        under, weights, gains = _without_vehicle_numbers(under, data)
        notes += _notes(base, under["vehicle"], data["vehicle"], weights, gains)
    return Layered(_merge(under, data), notes)


def _other_vehicle(folder: Path, under: Any, over: Any) -> bool:
    """Whether the layer names a vehicle file other than the base's: another path whose
    contents differ (a copy of the same file is the same vehicle; an unreadable one is
    another, and its loading reports it)."""
    if not isinstance(under, str) or not isinstance(over, str):
        return False
    try:
        first, second = (folder / under).resolve(), (folder / over).resolve()
        return first != second and first.read_bytes() != second.read_bytes()
    except (OSError, RuntimeError, ValueError):
        return True


def _block(data: Any, keys: tuple[str, ...]) -> Any:
    for key in keys:
        data = data.get(key) if isinstance(data, dict) else None
    return data


def _states(data: dict[str, Any], keys: tuple[str, ...]) -> bool:
    *parents, last = keys
    block = _block(data, tuple(parents))
    return isinstance(block, dict) and last in block


def _without_vehicle_numbers(
    under: dict[str, Any], over: dict[str, Any]
) -> tuple[dict[str, Any], list[str], list[str]]:
    """A copy of the base's mapping with its raw weights and stated PID gains and limits
    that `over` does not restate replaced (module docstring), and the dotted keys of each."""
    under = copy.deepcopy(under)
    weights: list[str] = []
    for block in _MPC_BLOCKS:
        phases = _block(under, (*block, "phases"))
        for name in phases if isinstance(phases, dict) else ():
            keys = (*block, "phases", name, "weights")
            given = _block(under, keys)
            if isinstance(given, dict) and given.get("kind") == "raw" and not _states(over, keys):
                phases[name]["weights"] = {"kind": "bryson"}
                weights.append(".".join(keys))
    pid = _block(under, _PID)
    gains: list[str] = []
    for name in (*AXES, "max_force"):
        value = pid.get(name) if isinstance(pid, dict) else None
        if isinstance(value, dict | list) and not _states(over, (*_PID, name)):
            pid[name] = "vehicle"
            gains.append(name)
    return under, weights, gains


def _notes(
    base: str, theirs: str, ours: str, weights: list[str], gains: list[str]
) -> tuple[str, ...]:
    """The notes of `_without_vehicle_numbers`' replacements (the files by name)."""
    if Path(theirs).name != Path(ours).name:
        theirs, ours = Path(theirs).name, Path(ours).name
    written = f"for {Path(base).name}'s vehicle ({theirs}), not this one ({ours})"
    notes = []
    if weights:
        notes.append(
            f"{', '.join(weights)}: raw weights written {written}: Bryson's rule applies "
            "instead (the default, weights: {kind: bryson}); state weights to choose"
        )
    if gains:
        notes.append(
            f"controllers.pid.{', '.join(gains)}: stated {written}: derived from this "
            "vehicle instead (as `vehicle`); state them to choose"
        )
    return tuple(notes)


def _merge(under: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    merged = dict(under)
    for key, value in over.items():
        base = merged.get(key)
        if isinstance(value, dict) and isinstance(base, dict) and _same_kind(base, value):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _same_kind(under: dict[str, Any], over: dict[str, Any]) -> bool:
    """False when both name a ``kind`` and they differ (a tagged block of another kind)."""
    return "kind" not in over or "kind" not in under or over["kind"] == under["kind"]
