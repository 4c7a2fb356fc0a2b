"""Compile the phase solvers on demand into the content-hashed cache and load them back.

The cache key is the SHA-256 of the generated C source (a function of the scenario's MPC
section, the vehicle model, the package's code and the CasADi version), the compile flags
and the compiler's name ($CC or cc): any change to any of them gives a new folder, so a
cached library can never be out of date with the code (generating the C takes ~25 ms;
compiling, seconds). The compiled Function keeps the in-process one's signature
(`casadi.external`), so the controller and the benchmark do not know where their step
runs. `cache_entry` and `install_cache_entry` move an entry to a process that does not
share this file system (a campaign's Dask workers).
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from uuv_casadi.codegen.cache import build_root, content_key, file_sha256
from uuv_casadi.codegen.compiler import (
    OPTIMISE_FLAGS,
    WARNING_FLAGS,
    CodegenError,
    compile_shared,
    compiler_name,
)
from uuv_casadi.codegen.generate import generate_c, write_step_sources
from uuv_casadi.formulation.phase import QpSolver
from uuv_casadi.formulation.signature import check_signature
from uuv_casadi.formulation.solvers import Execution, PhaseSolver

MANIFEST = "manifest.json"


def solver_key(solver: PhaseSolver) -> str:
    """Content hash of a phase solver's whole expression graph (CasADi serialisation)."""
    return content_key(solver.function.serialize())


def compiled_solver(solver: PhaseSolver, root: Path | None = None) -> PhaseSolver:
    """The compiled C version of an in-process `PhaseSolver`, built once per content hash.

    A cache entry is trusted only if its manifest, source and library all agree and the
    library is a whole ELF file; anything else (a partial build, a deleted or garbled
    manifest, a truncated or edited library, a file where the folder should be) is removed
    and rebuilt. Problems the cache cannot repair (no compiler, a failed compile, an
    unwritable build folder) are one-line `CodegenError`s.
    """
    library = _cached_library(
        solver.symbol, lambda folder: write_step_sources(solver, folder), solver.spec.solver, root
    )
    function = _load(solver.symbol, library)
    check_signature(function)
    return solver.running(Execution.C, function, library)


def compiled_function(function: ca.Function, root: Path | None = None) -> tuple[ca.Function, Path]:
    """Any numeric CasADi Function (SX or MX, code-generatable) compiled to C once per
    content hash and loaded back, with its library: the same cache and guarantees as
    `compiled_solver`."""
    symbol = function.name()
    library = _cached_library(
        symbol, lambda folder: [generate_c(f"{symbol}.c", [function], folder)], QpSolver.QRQP, root
    )
    return _load(symbol, library), library


def _cached_library(
    symbol: str,
    write_sources: Callable[[Path], list[Path]],
    qp_solver: QpSolver,
    root: Path | None,
) -> Path:
    """The verified library of `symbol` for the sources `write_sources` writes into a
    staging folder (built into the cache unless an entry with the same key verifies)."""
    root = root or build_root()
    try:
        root.mkdir(parents=True, exist_ok=True)
        staging = Path(
            tempfile.mkdtemp(prefix=f".{symbol}-", dir=root)
        )  # "-": CasADi rejects a path containing "<symbol>.c"
    except OSError as exc:
        raise CodegenError(f"cannot create the solver cache in {root} ({exc.strerror})") from None
    try:
        sources = write_sources(staging)
        key = content_key(
            [file_sha256(s) for s in sources], WARNING_FLAGS, OPTIMISE_FLAGS, compiler_name()
        )
        folder = root / f"{symbol}-{key}"
        library = _verified_library(folder, symbol)
        if library is None:
            _discard(folder)
            _build(symbol, sources, qp_solver, folder, key)
            library = _verified_library(folder, symbol)
            if library is None:
                raise CodegenError(f"the solver cache {folder} is not usable after a rebuild")
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return library


def _load(symbol: str, library: Path) -> ca.Function:
    try:
        return ca.external(symbol, str(library))
    except RuntimeError as exc:
        raise CodegenError(
            f"cannot load {library} ({str(exc).splitlines()[0][:120]}); "
            f"delete {library.parent} to rebuild it"
        ) from None


def cache_entry(library: Path) -> dict[str, bytes]:
    """The files of the verified cache entry holding `library`, by name: what a process
    without this file system needs to load the same solver (`install_cache_entry`)."""
    folder = library.parent
    symbol = library.name.removeprefix("lib").removesuffix(".so")
    if _verified_library(folder, symbol) != library:
        raise CodegenError(f"the solver cache {folder} is not usable; delete it to rebuild it")
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def install_cache_entry(name: str, files: dict[str, bytes], root: Path | None = None) -> Path:
    """Put a cache entry (`cache_entry`'s files) into this process's solver cache as folder
    `name`, atomically, unless a verified one is there; returns the folder. A later
    `compiled_solver` of the same solver loads it instead of compiling (the key is the
    same wherever the same code, flags and compiler path generate it)."""
    root = root or build_root()
    folder = root / name
    symbol = files.get(MANIFEST) and json.loads(files[MANIFEST]).get("symbol")
    if not isinstance(symbol, str) or Path(name).name != name or not name.startswith(symbol):
        raise CodegenError(f"not a solver cache entry: {name}")
    if _verified_library(folder, symbol) is not None:
        return folder
    try:
        root.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{symbol}-", dir=root))
        for file_name, data in files.items():
            (staging / Path(file_name).name).write_bytes(data)
        _discard(folder)
        try:
            os.replace(staging, folder)
        except OSError:
            shutil.rmtree(staging, ignore_errors=True)
            if _verified_library(folder, symbol) is None:  # not a concurrent install
                raise
    except OSError as exc:
        raise CodegenError(f"cannot write the solver cache {folder} ({exc})") from None
    if _verified_library(folder, symbol) is None:
        raise CodegenError(f"the shipped solver {name} does not verify (corrupt in transit?)")
    return folder


def _discard(folder: Path) -> None:
    """Remove a cache entry that failed verification (a folder, or a file in its place)."""
    try:
        if folder.is_dir() and not folder.is_symlink():
            shutil.rmtree(folder)
        elif folder.exists() or folder.is_symlink():
            folder.unlink()
    except OSError as exc:
        raise CodegenError(f"cannot remove the corrupt solver cache {folder} ({exc})") from None


def _build(symbol: str, sources: list[Path], qp_solver: QpSolver, folder: Path, key: str) -> None:
    """Compile the generated sources (in one staging folder) and move the folder into
    place atomically."""
    staging = sources[0].parent
    try:
        library = staging / f"lib{symbol}.so"
        compile_shared(sources, library, qp_solver, staging / "build.log")
        manifest = {
            "symbol": symbol,
            "key": key,
            "sources_sha256": _source_hashes(staging),
            "library_sha256": file_sha256(library),
        }
        (staging / MANIFEST).write_text(json.dumps(manifest, indent=2))
        try:
            os.replace(staging, folder)
        except OSError:
            if _verified_library(folder, symbol) is None:  # not a concurrent success
                raise
    except CodegenError as exc:
        log = folder.parent / f"{folder.name}.build.log"
        if (staging / "build.log").is_file():
            shutil.copy(staging / "build.log", log)
        raise CodegenError(str(exc).replace(str(staging / "build.log"), str(log))) from None
    except OSError as exc:
        raise CodegenError(f"cannot write the solver cache {folder} ({exc})") from None


def _verified_library(folder: Path, symbol: str) -> Path | None:
    """The entry's library if manifest, source, library and ELF structure all agree."""
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
        library = folder / f"lib{symbol}.so"
        fresh = (
            isinstance(manifest, dict)
            and manifest.get("symbol") == symbol
            and (folder / f"{symbol}.c").is_file()
            and _source_hashes(folder) == manifest.get("sources_sha256")
            and file_sha256(library) == manifest.get("library_sha256")
            and whole_elf(library)
        )
    except (OSError, ValueError, TypeError):
        return None
    return library if fresh else None


def _source_hashes(folder: Path) -> dict[str, str]:
    """SHA-256 of every C source and header in a cache folder, by file name."""
    return {p.name: file_sha256(p) for p in sorted(folder.iterdir()) if p.suffix in (".c", ".h")}


def whole_elf(path: Path) -> bool:
    """True if `path` is an ELF file at least as long as its headers say (a truncated
    shared object would crash the process that maps it, not fail to load)."""
    with path.open("rb") as f:
        head = f.read(64)
        size = os.fstat(f.fileno()).st_size
    if len(head) < 52 or head[:4] != b"\x7fELF" or head[4] not in (1, 2) or head[5] not in (1, 2):
        return False
    order = "<" if head[5] == 1 else ">"
    if head[4] == 2:  # 64-bit
        if len(head) < 64:
            return False
        phoff, shoff = struct.unpack_from(order + "QQ", head, 0x20)
        phentsize, phnum, shentsize, shnum = struct.unpack_from(order + "HHHH", head, 0x36)
    else:
        phoff, shoff = struct.unpack_from(order + "II", head, 0x1C)
        phentsize, phnum, shentsize, shnum = struct.unpack_from(order + "HHHH", head, 0x2A)
    return size >= max(phoff + phentsize * phnum, shoff + shentsize * shnum)
