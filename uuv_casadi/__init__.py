"""uuv_casadi: QLPV-MPC docking of a UUV onto a moving mother ship.

The package is layered, and data flows one way (docs/architecture.md's layer table; checked by
tests/test_layers.py): errors / config / frames -> model -> scheduling -> discretisation
-> formulation -> codegen -> controller -> guidance -> mission -> scenario -> simulation
-> metrics -> plots -> reporting -> bench -> campaign -> cli.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from uuv_casadi.errors import UserError

#: The one version number: pyproject reads it (setuptools' dynamic version), `--version`
#: prints it and every content key includes it.
__version__ = "0.1.0"


def data_folder(package: str) -> Path:
    """The folder of one of the package's data-only subpackages (`uuv_casadi.codegen.templates`,
    `uuv_casadi.examples.configs`, `uuv_casadi.examples.models`: folders of the checkout that
    pyproject maps into the package), found by the import system as any subpackage is, so
    the same lookup works in an editable install and in an installed wheel. The package is
    located, not imported: its ``__init__.py`` never runs, so no ``__pycache__`` lands
    among the data."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise UserError(f"{package} is missing: uuv_casadi is installed incompletely; reinstall it")
    return Path(next(iter(spec.submodule_search_locations)))
