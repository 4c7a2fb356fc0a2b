"""DAQP's C sources for the export: the daqp sdist from the package index, hash-checked.

CasADi 3.8.2's generated DAQP calls and its shipped headers match DAQP 0.5.1 (the headers
are identical to those of the `daqp` 0.5.1 sdist, apart from DAQP's own codegen.h; newer
releases changed the structs), so the export compiles exactly that version. The sdist is
fetched once with ``pip download --no-deps --no-binary daqp daqp==0.5.1`` into the build
cache, or taken from ``--daqp-source PATH`` (the tarball or its unpacked folder) on a
machine without network. A tarball must have the known SHA-256; a folder's headers must
equal the casadi wheel's, so a mismatched DAQP never builds silently.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from uuv_casadi.codegen.cache import build_root
from uuv_casadi.codegen.compiler import CodegenError, casadi_dir

DAQP_VERSION = "0.5.1"
DAQP_SDIST = f"daqp-{DAQP_VERSION}.tar.gz"
DAQP_SDIST_SHA256 = "2e81a0bfa2f6e36e53c6fcc55d962c5b7f61d93a97909f6350c1fe26ce37af58"
_CSRC = "csrc"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _download(into: Path) -> Path:
    """pip download the sdist into `into` (no build, no dependencies)."""
    into.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps",
           "--no-binary", "daqp", f"daqp=={DAQP_VERSION}", "-d", str(into)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    tarball = into / DAQP_SDIST
    if proc.returncode != 0 or not tarball.is_file():
        reason = (proc.stderr.strip().splitlines() or ["no output"])[-1][:120]
        raise CodegenError(
            f"cannot download the daqp {DAQP_VERSION} sdist from the package index ({reason}); "
            f"pass --daqp-source PATH ({DAQP_SDIST} or its unpacked folder)"
        )
    return tarball


def _checked_tarball(tarball: Path) -> Path:
    digest = _sha256(tarball)
    if digest != DAQP_SDIST_SHA256:
        raise CodegenError(
            f"{tarball}: SHA-256 {digest[:16]}... is not that of {DAQP_SDIST} "
            f"({DAQP_SDIST_SHA256[:16]}...); pass the daqp {DAQP_VERSION} sdist"
        )
    return tarball


def _unpacked(tarball: Path) -> Path:
    """The sdist's top folder, unpacked once next to the tarball."""
    folder = tarball.parent / f"daqp-{DAQP_VERSION}"
    if (folder / _CSRC / "src").is_dir():
        return folder
    with tempfile.TemporaryDirectory(dir=tarball.parent) as tmp:
        with tarfile.open(tarball) as archive:
            archive.extractall(tmp, filter="data")
        shutil.rmtree(folder, ignore_errors=True)
        Path(tmp, f"daqp-{DAQP_VERSION}").rename(folder)
    return folder


def _check_headers(folder: Path) -> None:
    """Every header CasADi ships for DAQP must equal the source's (codegen.h excepted)."""
    shipped = casadi_dir() / "include" / "daqp"
    for header in sorted(shipped.glob("*.h")):
        if header.name == "codegen.h":
            continue
        ours = folder / _CSRC / "include" / header.name
        if not ours.is_file() or ours.read_bytes() != header.read_bytes():
            raise CodegenError(
                f"{ours}: differs from the DAQP header casadi {shipped.parent.parent.name} "
                f"was built with; use the daqp {DAQP_VERSION} sdist"
            )


def daqp_source(path: Path | None = None) -> Path:
    """The unpacked, verified DAQP source folder (with csrc/ and LICENSE)."""
    if path is None:
        cache = build_root() / "daqp-source"
        tarball = cache / DAQP_SDIST
        if not (tarball.is_file() and _sha256(tarball) == DAQP_SDIST_SHA256):
            tarball.unlink(missing_ok=True)
            tarball = _download(cache)
        folder = _unpacked(_checked_tarball(tarball))
    elif path.is_file():
        _checked_tarball(path)
        cache = build_root() / "daqp-source"
        cache.mkdir(parents=True, exist_ok=True)
        if path.resolve() != (cache / DAQP_SDIST).resolve():
            shutil.copy(path, cache / DAQP_SDIST)
        folder = _unpacked(cache / DAQP_SDIST)
    elif path.is_dir():
        folder = path
    else:
        raise CodegenError(f"--daqp-source {path}: no such file or folder")
    if not (folder / _CSRC / "src").is_dir() or not (folder / "LICENSE").is_file():
        raise CodegenError(f"{folder}: not a daqp source folder (expected csrc/src and LICENSE)")
    if casadi_dir().joinpath("include", "daqp").is_dir():
        _check_headers(folder)
    return folder


def copy_daqp(into: Path, source: Path) -> None:
    """Copy DAQP's headers, C sources and licence into `into` (the export's daqp/)."""
    shutil.rmtree(into, ignore_errors=True)
    (into / "include").mkdir(parents=True)
    (into / "src").mkdir()
    for header in sorted((source / _CSRC / "include").glob("*.h")):
        shutil.copy(header, into / "include" / header.name)
    for c_file in sorted((source / _CSRC / "src").glob("*.c")):
        shutil.copy(c_file, into / "src" / c_file.name)
    shutil.copy(source / "LICENSE", into / "LICENSE")
    (into / "README.md").write_text(
        f"# DAQP {DAQP_VERSION}\n\n"
        "The dual active-set QP solver by Daniel Arnström (MIT licence: `LICENSE`), copied\n"
        f"unmodified from the `daqp` {DAQP_VERSION} source distribution on PyPI\n"
        f"(`{DAQP_SDIST}`, SHA-256 `{DAQP_SDIST_SHA256}`). The phase Makefiles compile\n"
        "`src/*.c` with the same `CC` and `CFLAGS` as the step; the step calls it on its own\n"
        "work array, so `api.c` (the only file that allocates) is never linked.\n"
    )
