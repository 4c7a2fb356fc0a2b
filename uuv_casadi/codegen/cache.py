"""Content keys and the build root for compiled solvers and cached recordings.

`content_key` hashes any plain value (dataclasses, enums, arrays, bytes); the solver cache
(`codegen.compiled`) keys each folder by the SHA-256 of the generated C source, the compile
flags and the compiler, so equal keys mean equal code. Each folder holds the generated C,
the shared object and a manifest of their SHA-256; one whose files disagree is stale.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import os
import platform
import sys
from pathlib import Path
from typing import Any

import casadi as ca

import uuv_casadi


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, dict):
        return {str(_plain(k)): _plain(v) for k, v in sorted(value.items())}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def content_key(*parts: Any) -> str:
    """SHA-256 (hex, 16 chars) of the canonical JSON of `parts` plus the tool versions and
    the machine (a shipped build is found only where it runs)."""
    payload = {
        "parts": [_plain(p) for p in parts],
        "uuv_casadi": uuv_casadi.__version__,
        "casadi": ca.__version__,
        "machine": [platform.machine(), sys.platform],
    }
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def build_root() -> Path:
    """$UUV_CASADI_BUILD_DIR, else build/solvers in a source checkout, else ~/.cache/uuv_casadi."""
    env = os.environ.get("UUV_CASADI_BUILD_DIR")
    if env:
        return Path(env)
    checkout = Path(__file__).resolve().parents[2]
    if (checkout / "pyproject.toml").is_file():
        return checkout / "build" / "solvers"
    return Path.home() / ".cache" / "uuv_casadi"
