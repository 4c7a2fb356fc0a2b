"""The shipped example files, written out for a user: `uuv-casadi examples DIR`.

The checkout's ``configs/`` (the paper scenario, the Monte Carlo and step-test configs and
``configs/scenarios/``) and ``models/`` (the vehicle and the mother ship) are package data
(`uuv_casadi.example_configs`, `uuv_casadi.example_models`). They are written into
``DIR/configs`` and ``DIR/models``, laid out as in the checkout, so every ``vehicle:``,
``mothership:`` and ``base:`` path (relative to its file) resolves there too.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from uuv_casadi import data_folder
from uuv_casadi.errors import UserError

#: Folder under DIR -> the package holding its files.
EXAMPLE_PACKAGES = {"configs": "uuv_casadi.example_configs", "models": "uuv_casadi.example_models"}


def shipped_config(name: str) -> Path:
    """The packaged example config `name` (e.g. ``paper_docking.yaml``): a command's default
    wherever it is run from."""
    return data_folder(EXAMPLE_PACKAGES["configs"]) / name


def example_files() -> dict[Path, Path]:
    """Every example file: its path under DIR -> the shipped file, in a stable order."""
    files = {}
    for folder, package in EXAMPLE_PACKAGES.items():
        root = data_folder(package)
        for path in sorted(root.rglob("*.yaml")):
            files[folder / path.relative_to(root)] = path
    return files


def write_examples(out: Path, force: bool = False) -> list[Path]:
    """Write every example file under `out`; returns the paths written. Unless `force`,
    nothing is written if any of them exists (a `UserError` names the first)."""
    files = example_files()
    if not force:
        for relative in files:
            if os.path.lexists(out / relative):
                raise UserError(f"{out / relative} exists; pass --force to overwrite it")
    written = []
    for relative, source in files.items():
        target = out / relative
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)
        except OSError as exc:
            raise UserError(f"cannot write {target}: {exc.strerror or exc}") from None
        written.append(target)
    return written
