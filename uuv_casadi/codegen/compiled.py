"""Compile the phase solvers on demand into the content-hashed cache and load them back.

The cache key is the SHA-256 of the generated C source (a function of the scenario's MPC
section, the vehicle model, the package's code and the CasADi version), the compile flags
and the compiler's name ($CC or cc): any change to any of them gives a new folder, so a
cached library can never be out of date with the code (generating the C takes ~25 ms;
compiling, seconds). The compiled Function keeps the in-process one's signature
(`casadi.external`), so the controller and the benchmark do not know where their step
runs; they call it through `codegen.loaded` (work arrays of their own, so the DAQP step
starts from the last working set). `cache_entry` and `install_cache_entry` move an entry
to a process that does not share this file system (a campaign's Dask workers).
"""

from __future__ import annotations

import functools
import hashlib
import os
import struct
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from uuv_casadi.codegen.cache import content_key, file_sha256
from uuv_casadi.codegen.compiler import (
    OPTIMISE_FLAGS,
    WARNING_FLAGS,
    CodegenError,
    compile_shared,
    compiler_name,
)
from uuv_casadi.codegen.entries import (
    CacheRoot,
    ShippedEntry,
    check_shipped,
    entry_name,
    split_entry_name,
    tree_sha256,
    verified_files,
    write_manifest,
)
from uuv_casadi.codegen.generate import generate_c, uses_daqp_glue, write_step_sources
from uuv_casadi.codegen.loaded import LoadedCall
from uuv_casadi.errors import UserError
from uuv_casadi.formulation.phase import QpSolver
from uuv_casadi.formulation.signature import check_signature
from uuv_casadi.formulation.solvers import Execution, PhaseSolver
from uuv_casadi.safe_files import write_bytes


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
    function, library = _load_cached(
        solver.symbol, lambda folder: write_step_sources(solver, folder), solver.spec.solver, root
    )
    check_signature(function)
    buffered = functools.partial(LoadedCall, library=library, warm_start=uses_daqp_glue(solver))
    return solver.running(Execution.C, function, library, buffered)


def compiled_function(function: ca.Function, root: Path | None = None) -> tuple[ca.Function, Path]:
    """Any numeric CasADi Function (SX or MX, code-generatable) compiled to C once per
    content hash and loaded back, with its library: the same cache and guarantees as
    `compiled_solver`."""
    symbol = function.name()
    return _load_cached(
        symbol, lambda folder: [generate_c(f"{symbol}.c", [function], folder)], QpSolver.QRQP, root
    )


def _load_cached(
    symbol: str,
    write_sources: Callable[[Path], list[Path]],
    qp_solver: QpSolver,
    root: Path | None,
) -> tuple[ca.Function, Path]:
    """The verified library of `symbol` loaded, with its path; if the entry vanished
    between its verification and the load (another process removed a stale copy, or a
    user cleared the cache), it is found or built again once."""
    library = _cached_library(symbol, write_sources, qp_solver, root)
    try:
        return _load(symbol, library), library
    except CodegenError:
        if os.path.lexists(library):
            raise
    library = _cached_library(symbol, write_sources, qp_solver, root)
    return _load(symbol, library), library


def _cached_library(
    symbol: str,
    write_sources: Callable[[Path], list[Path]],
    qp_solver: QpSolver,
    root: Path | None,
) -> Path:
    """The verified library of `symbol` for the sources `write_sources` writes into a
    staging folder (built into the cache unless an entry with the same key verifies)."""
    cache = CacheRoot.open(root)
    staging = cache.staging(symbol)
    try:
        sources = write_sources(staging)
        key = content_key(
            [file_sha256(s) for s in sources], WARNING_FLAGS, OPTIMISE_FLAGS, compiler_name()
        )
        folder = cache.entry(entry_name(symbol, key))
        library = _verified_library(folder, symbol, key)
        if library is None:
            _build(cache, symbol, sources, qp_solver, folder, key)
            library = _verified_library(folder, symbol, key)
            if library is None:
                raise CodegenError(f"the solver cache {folder} is not usable after a rebuild")
    finally:
        cache.remove(staging)
    return library


def _load(symbol: str, library: Path) -> ca.Function:
    try:
        return ca.external(symbol, str(library))
    except RuntimeError as exc:
        raise CodegenError(
            f"cannot load {library} ({str(exc).splitlines()[0][:120]}); "
            f"delete {library.parent} to rebuild it"
        ) from None


def cache_entry(library: Path) -> ShippedEntry:
    """The files of the verified cache entry holding `library`, by name: what a process
    without this file system needs to load the same solver (`install_cache_entry`)."""
    folder = library.parent
    symbol, key = split_entry_name(folder.name)
    if _verified_library(folder, symbol, key) != library:
        raise CodegenError(f"the solver cache {folder} is not usable; delete it to rebuild it")
    hashes = verified_files(folder, symbol, key) or {}
    files = {name: (folder / name).read_bytes() for name in hashes}
    if {name: hashlib.sha256(data).hexdigest() for name, data in files.items()} != hashes:
        raise CodegenError(f"the solver cache {folder} changed while it was read")
    return ShippedEntry(files, hashes)


def install_cache_entry(name: str, entry: ShippedEntry, root: Path | None = None) -> Path:
    """Put a shipped cache entry into this process's solver cache as folder `name`,
    atomically, unless a verified one is there; returns the folder. Its name, file names
    and bytes are checked against the pattern and the parent's hashes before anything is
    written; a failed install leaves nothing behind. A later `compiled_solver` of the same
    solver loads it instead of compiling (the key is the same wherever the same code,
    flags and compiler path generate it)."""
    cache = CacheRoot.open(root)
    folder = cache.entry(name)
    symbol, key = split_entry_name(name)
    if not isinstance(entry, ShippedEntry):
        raise CodegenError(f"the shipped entry {name!r} is malformed ({type(entry).__name__})")
    check_shipped(name, entry.files, entry.sha256, (f"{symbol}.c", f"lib{symbol}.so"))
    if _verified_library(folder, symbol, key) is not None:
        return folder
    staging = cache.staging(symbol)
    try:
        for file_name, data in entry.files.items():
            write_bytes(staging / file_name, data, root=staging)
        if not whole_elf(staging / f"lib{symbol}.so"):
            raise CodegenError(f"the shipped solver {name} is not a whole shared object")
        write_manifest(staging, symbol, key, entry.sha256)
        cache.publish(staging, folder, lambda: _verified_library(folder, symbol, key) is not None)
    except OSError as exc:
        raise CodegenError(f"cannot write the solver cache {folder} ({exc})") from None
    finally:
        cache.remove(staging)
    if _verified_library(folder, symbol, key) is None:
        raise CodegenError(f"the shipped solver {name} does not verify after installing")
    return folder


def _build(
    cache: CacheRoot, symbol: str, sources: list[Path], qp_solver: QpSolver, folder: Path, key: str
) -> None:
    """Compile the generated sources (in one staging folder), sign its manifest and move
    the folder into place atomically."""
    staging = sources[0].parent
    try:
        library = staging / f"lib{symbol}.so"
        compile_shared(sources, library, qp_solver, staging / "build.log")
        write_manifest(staging, symbol, key, tree_sha256(staging))
        cache.publish(staging, folder, lambda: _verified_library(folder, symbol, key) is not None)
    except CodegenError as exc:
        message = str(exc)
        if (staging / "build.log").is_file():  # kept beside the entry: staging is removed
            try:
                log = cache.write_log(
                    f"{folder.name}.build.log", (staging / "build.log").read_bytes()
                )
                message = message.replace(str(staging / "build.log"), str(log))
            except (OSError, UserError) as log_error:
                message += f" (the log could not be kept: {log_error})"
        raise CodegenError(message) from None
    except OSError as exc:
        raise CodegenError(f"cannot write the solver cache {folder} ({exc})") from None


def _verified_library(folder: Path, symbol: str, key: str) -> Path | None:
    """The entry's library if its signed manifest lists the library and the source and
    every listed file verifies, and the library is a whole ELF file."""
    library = folder / f"lib{symbol}.so"
    files = verified_files(folder, symbol, key)
    if files is None or not {library.name, f"{symbol}.c"} <= set(files):
        return None
    try:
        return library if whole_elf(library) else None
    except OSError:
        return None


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
