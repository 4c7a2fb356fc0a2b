"""Scenario files that start from another: ``base: ../paper_docking.yaml``.

A scenario may name one base file (its path relative to the scenario). The base is loaded
first (it may have a base of its own) and the scenario's keys are laid over it: mappings
merge key by key, anything else (numbers, strings, lists, null) replaces the base's value,
so ``prescribed: null`` removes a block the base gives. A mapping that names a different
``kind`` than the base's (``weights: {kind: bryson}`` over ``{kind: raw, raw: ...}``)
replaces it whole: the base's blocks belong to the other kind. The base's `vehicle` and
`mothership` paths keep pointing at the base's files. The merged mapping is then validated
like any scenario, so an unknown key is an error whichever file it came from.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from uuv_casadi.config import load_yaml
from uuv_casadi.errors import ConfigError

MAX_BASE_CHAIN = 8  # a scenario, its base, the base's base, ...
_PATH_KEYS = ("vehicle", "mothership")  # file paths, relative to the file that names them


def scenario_mapping(path: str | Path) -> dict[str, Any]:
    """The scenario file's mapping with its bases laid under it (see the module docstring)."""
    return _layered(Path(path), ())


def _layered(path: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    data = load_yaml(path)
    if "base" not in data:
        return data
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
    under = _layered(base_path, (*chain, path.resolve()))
    for key in _PATH_KEYS:
        if isinstance(under.get(key), str):
            under[key] = os.path.relpath(base_path.parent / under[key], path.parent)
    return _merge(under, data)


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
