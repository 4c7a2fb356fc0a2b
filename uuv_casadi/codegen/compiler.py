"""The C toolchain: which compiler, which QP solver library, one compile of a shared object.

The compiler is `$CC` if set, else `cc`. QP solvers that need a library (DAQP) use the
headers and static library that the casadi wheel ships, so a built object depends on libc
and libm only.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from uuv_casadi.errors import UserError
from uuv_casadi.formulation.phase import QpSolver
from uuv_casadi.safe_files import open_for_write

WARNING_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter")
OPTIMISE_FLAGS = ("-O3",)


class CodegenError(UserError):
    """Generating, compiling or loading a solver failed; the message names the log file."""


def casadi_dir() -> Path:
    """The installed casadi package folder (its include/ and static solver libraries)."""
    return Path(ca.__file__).resolve().parent


@dataclass(frozen=True)
class SolverLibrary:
    """What a QP solver needs at compile and link time."""

    include_dirs: tuple[Path, ...]
    libraries: tuple[Path, ...]


def solver_library(solver: QpSolver) -> SolverLibrary:
    """Headers and static libraries for `solver` (none for the self-contained qrqp)."""
    if solver is QpSolver.QRQP:
        return SolverLibrary((), ())
    root = casadi_dir()
    lib = root / "libdaqpstat.a"
    if not lib.is_file() or not (root / "include" / "daqp").is_dir():
        raise CodegenError(
            f"the casadi wheel at {root} has no DAQP headers/libdaqpstat.a; "
            "use `solver: qrqp` or install a casadi wheel that ships DAQP"
        )
    return SolverLibrary((root / "include", root / "include" / "daqp"), (lib,))


def compiler_name() -> str:
    """The C compiler as named ($CC, else cc): part of a cache key, so a loaded cache
    entry needs no compiler on this machine, and another CC builds its own entry."""
    return os.environ.get("CC", "cc")


def compiler_available() -> bool:
    """True if $CC (or cc) is on PATH."""
    return shutil.which(compiler_name()) is not None


def find_compiler() -> str:
    """Path of the C compiler ($CC or cc); a clear error if there is none."""
    name = compiler_name()
    path = shutil.which(name)
    if path is None:
        source = "the CC variable" if "CC" in os.environ else "the default (CC unset)"
        raise CodegenError(
            f"no C compiler: '{name}' from {source} is not on PATH; "
            "install gcc/clang or set CC to a C compiler"
        )
    return path


def compile_shared(sources: list[Path], output: Path, solver: QpSolver, log: Path) -> None:
    """Compile a step's C files into a shared object; the compiler's output goes to `log`."""
    compiler = find_compiler()
    lib = solver_library(solver)
    cmd = [compiler, *WARNING_FLAGS, *OPTIMISE_FLAGS, "-fPIC", "-shared"]
    cmd += [str(s) for s in sources] + ["-o", str(output), f"-I{sources[0].parent}"]
    cmd += [f"-I{d}" for d in lib.include_dirs]
    cmd += [str(p) for p in lib.libraries] + ["-lm"]
    with open_for_write(log) as handle:
        handle.write((" ".join(cmd) + "\n").encode())
        handle.flush()
        proc = subprocess.run(cmd, stdout=handle, stderr=subprocess.STDOUT, check=False)
    if proc.returncode != 0 or not output.is_file():
        raise CodegenError(
            f"compiling {sources[0].name} with {compiler} failed (exit {proc.returncode}); "
            f"see {log}"
        )
