"""Compile the phase solvers on demand into the content-hashed cache and load them back.

The cache key is the SHA-256 of the generated C source (a function of the scenario's MPC
section, the vehicle model, the package's code and the CasADi version), the compile flags
and the compiler: any change to any of them gives a new folder, so a cached library can
never be out of date with the code (generating the C takes ~25 ms; compiling, seconds).
The compiled Function keeps the in-process one's signature (`casadi.external`), so the
controller and the benchmark do not know where their step runs.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import casadi as ca

from uuv_casadi.codegen.cache import build_root, content_key, file_sha256
from uuv_casadi.codegen.compiler import (
    WARNING_FLAGS,
    CodegenError,
    compile_shared,
    find_compiler,
)
from uuv_casadi.codegen.generate import write_c_sources
from uuv_casadi.formulation.solvers import Execution, PhaseSolver

MANIFEST = "manifest.json"


def solver_key(solver: PhaseSolver) -> str:
    """Content hash of a phase solver's whole expression graph (CasADi serialisation)."""
    return content_key(solver.function.serialize())


def compiled_solver(solver: PhaseSolver, root: Path | None = None) -> PhaseSolver:
    """The compiled C version of an in-process `PhaseSolver`, built once per content hash."""
    root = root or build_root()
    root.mkdir(parents=True, exist_ok=True)
    staging = Path(
        tempfile.mkdtemp(prefix=f".{solver.symbol}-", dir=root)
    )  # "-": CasADi rejects a path containing "<symbol>.c"
    try:
        source, _ = write_c_sources(solver.function, staging)
        key = content_key(file_sha256(source), WARNING_FLAGS, find_compiler())
        folder = root / f"{solver.symbol}-{key}"
        if not (folder / MANIFEST).is_file():
            _build(solver, staging, folder, key)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    library = _verified_library(folder, solver.symbol)
    try:
        function = ca.external(solver.symbol, str(library))
    except RuntimeError as exc:
        raise CodegenError(
            f"cannot load {library} ({str(exc).splitlines()[0][:120]}); "
            f"delete {folder} to rebuild it"
        ) from None
    return solver.running(Execution.C, function)


def _build(solver: PhaseSolver, staging: Path, folder: Path, key: str) -> None:
    """Compile the generated source in `staging` and move the folder into place atomically."""
    try:
        source = staging / f"{solver.symbol}.c"
        library = staging / f"lib{solver.symbol}.so"
        compile_shared(source, library, solver.spec.solver, staging / "build.log")
        manifest = {
            "symbol": solver.symbol,
            "key": key,
            "source_sha256": file_sha256(source),
            "library_sha256": file_sha256(library),
        }
        (staging / MANIFEST).write_text(json.dumps(manifest, indent=2))
        try:
            os.replace(staging, folder)
        except OSError:
            if not (folder / MANIFEST).is_file():  # not a concurrent builder's success
                raise
    except CodegenError as exc:
        log = folder.parent / f"{folder.name}.build.log"
        if (staging / "build.log").is_file():
            shutil.copy(staging / "build.log", log)
        raise CodegenError(str(exc).replace(str(staging / "build.log"), str(log))) from None


def _verified_library(folder: Path, symbol: str) -> Path:
    manifest_path = folder / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text())
        source = folder / f"{symbol}.c"
        library = folder / f"lib{symbol}.so"
        fresh = (
            manifest["symbol"] == symbol
            and file_sha256(source) == manifest["source_sha256"]
            and file_sha256(library) == manifest["library_sha256"]
        )
    except (OSError, ValueError, KeyError):
        fresh = False
    if not fresh:
        raise CodegenError(
            f"stale or corrupt solver cache {folder} (files disagree with {MANIFEST}); "
            "delete that folder to rebuild it"
        )
    return library
