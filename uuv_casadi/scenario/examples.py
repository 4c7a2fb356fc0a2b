"""The shipped example files, written out for a user: `uuv-casadi examples DIR`.

The checkout's ``configs/`` (the paper scenario, the Monte Carlo and step-test configs and
``configs/scenarios/``) and ``models/`` (the vehicle and the mother ship) are package data
(`uuv_casadi.examples.configs`, `uuv_casadi.examples.models`: side by side in the installed
package as in the checkout, so the shipped files work in place as the commands' defaults).
They are written into ``DIR/configs`` and ``DIR/models``, laid out as in the checkout, so
every ``vehicle:``, ``mothership:`` and ``base:`` path (relative to its file) resolves there
too.

A run is all or nothing: the whole set is written into a private staging folder inside
DIR, then each file is renamed into place; if anything fails, the files already placed
are taken back (and, with ``--force``, the ones they replaced restored), so DIR is left
as it was. Nothing is written through a link: a symbolic or hard link where a file goes
is replaced (with ``--force``), never written through, and a linked folder below DIR
(``configs/`` a symlink, say) is refused in one line before anything is written.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from pathlib import Path

from uuv_casadi import data_folder
from uuv_casadi.errors import UserError
from uuv_casadi.safe_files import check_no_links_below, write_bytes

#: Folder under DIR -> the package holding its files.
EXAMPLE_PACKAGES = {
    "configs": "uuv_casadi.examples.configs",
    "models": "uuv_casadi.examples.models",
}
_STAGING_PREFIX = ".uuv-casadi-examples-"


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
    """Write every example file under `out`, all or nothing; returns the paths written.

    Unless `force`, nothing is written if any of them exists (a `UserError` names the
    first). With `force`, an existing file, symbolic link or hard link at a target is
    replaced by a new file (a link's target is never touched). A linked folder below
    `out` or a folder where a file goes is one `UserError` line, and nothing is written;
    a failure part-way (a full disk, say) leaves `out` as it was.
    """
    files = example_files()
    for relative in files:
        _check_target(out, relative, force)
    made = _make_folders(Path(os.path.abspath(out)), [])
    try:
        staging = Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=os.path.abspath(out)))
    except OSError as exc:
        _remove_folders(made)
        raise UserError(f"cannot write {out}: {exc.strerror or exc}") from None
    try:
        _stage(staging / "new", files)
        written = _place(out, staging, list(files), made)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        _remove_folders(made)
        raise
    shutil.rmtree(staging, ignore_errors=True)
    return written


def _check_target(out: Path, relative: Path, force: bool) -> None:
    """Refuse, before anything is written, a target that exists (unless `force`), a
    folder where the file goes and a linked folder between `out` and it."""
    check_no_links_below(out, relative.parent)
    target = out / relative
    try:
        info = os.lstat(target)
    except FileNotFoundError:
        info = None
    except OSError as exc:  # e.g. a component of the path is a file
        raise UserError(f"cannot write {target}: {exc.strerror or exc}") from None
    if info is None:
        return
    if not force:
        raise UserError(f"{target} exists; pass --force to overwrite it")
    if stat.S_ISDIR(info.st_mode):
        raise UserError(f"cannot write {target}: it is a folder")


def _make_folders(folder: Path, made: list[Path]) -> list[Path]:
    """Create `folder` and its missing parents, appending each one created to `made`."""
    missing = []
    while not os.path.lexists(folder):
        missing.append(folder)
        folder = folder.parent
    for path in reversed(missing):
        try:
            path.mkdir()
        except OSError as exc:
            _remove_folders(made)
            raise UserError(f"cannot write {path}: {exc.strerror or exc}") from None
        made.append(path)
    return made


def _remove_folders(made: list[Path]) -> None:
    """Remove the folders this run created, newest first (each only if empty)."""
    for folder in reversed(made):
        with contextlib.suppress(OSError):
            folder.rmdir()
    made.clear()


def _stage(staging: Path, files: dict[Path, Path]) -> None:
    """Every example file written under `staging` (a private new folder)."""
    for relative, source in files.items():
        target = staging / relative
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            write_bytes(target, source.read_bytes(), root=staging)
        except OSError as exc:
            raise UserError(f"cannot write {target}: {exc.strerror or exc}") from None


def _place(out: Path, staging: Path, relatives: list[Path], made: list[Path]) -> list[Path]:
    """Rename each staged file into place under `out` (a file or link already there moved
    into `staging` first); on any failure, undo every rename done, newest first."""
    done: list[tuple[Path, Path | None, bool]] = []  # (target, its old file, placed)
    try:
        for relative in relatives:
            target = out / relative
            check_no_links_below(out, relative.parent)  # again: nothing swapped since
            _make_folders(Path(os.path.abspath(out / relative.parent)), made)
            old = None
            if os.path.lexists(target):
                old = staging / "old" / relative
                old.parent.mkdir(parents=True, exist_ok=True)
                os.rename(target, old)  # moves a link itself, never what it points to
            done.append((target, old, False))
            os.rename(staging / "new" / relative, target)
            done[-1] = (target, old, True)
    except BaseException as exc:
        failed = target
        for placed_at, old, placed in reversed(done):
            with contextlib.suppress(OSError):
                if placed:
                    os.unlink(placed_at)
                if old is not None:
                    os.rename(old, placed_at)
        if isinstance(exc, OSError):
            raise UserError(f"cannot write {failed}: {exc.strerror or exc}") from None
        raise
    return [target for target, _, _ in done]
