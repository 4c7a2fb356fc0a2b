"""Write a phase's step Function as C source and header (CasADi's code generator)."""

from __future__ import annotations

from pathlib import Path

import casadi as ca


def write_c_sources(function: ca.Function, folder: Path) -> tuple[Path, Path]:
    """Generate ``<name>.c`` and ``<name>.h`` into `folder`; returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    name = function.name()
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    gen.add(function)
    gen.generate(f"{folder}/")
    return folder / f"{name}.c", folder / f"{name}.h"


def work_sizes(function: ca.Function) -> dict[str, int]:
    """Work-array entries of a Function: sz_arg, sz_res, sz_iw, sz_w."""
    return {
        "sz_arg": int(function.sz_arg()),
        "sz_res": int(function.sz_res()),
        "sz_iw": int(function.sz_iw()),
        "sz_w": int(function.sz_w()),
    }
