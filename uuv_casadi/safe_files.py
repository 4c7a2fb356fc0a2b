"""Files the project writes or reads on a path someone else may have prepared.

Every file the toolkit writes into a folder it does not own outright (an `examples`
target, the build cache, a runtime's log) is opened here: never through a symbolic link
or a hard link the project did not create, never through a linked folder below the root
it was given. Every file it reads whose size or kind it does not control (a replayed log,
a topic map, the cache's signing key) is read here: a regular file, at most so many bytes,
never blocking on a FIFO. Each refusal is one `UnsafePathError` line naming the path.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path
from typing import BinaryIO

from uuv_casadi.errors import UserError

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_LINK = "is a symbolic link; refusing to write through it"


class UnsafePathError(UserError):
    """A path the toolkit would write or read is a link, not a regular file, or too big."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{path}: {reason}")


def output_folder(path: str | Path, flag: str = "--out") -> Path:
    """The folder `path`, created (with its parents) for a command to write its outputs
    into; a one-line `UserError` naming `flag`, the path and why when it cannot be: a file
    where a folder should be (the path or a parent), no permission, a read-only file
    system. Called before anything runs, so an unwritable output fails with exit 2, not
    after the run."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise UserError(f"{flag}: {folder} is a file; expected a folder (or a new name)") from None
    except NotADirectoryError:
        file = next((p for p in folder.parents if p.exists()), folder)
        raise UserError(f"{flag}: cannot create the folder {folder}: {file} is a file") from None
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise UserError(f"{flag}: cannot create the folder {folder} ({reason})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UserError(f"{flag}: cannot write into the folder {folder} (no permission)")
    return folder


def check_no_links_below(root: str | Path, path: str | Path) -> Path:
    """`path` (absolute, or relative to `root`) as an absolute path, after checking that it
    lies inside `root` and that no existing component between `root` and it, the last one
    included, is a symbolic link. `root` itself may be reached through links."""
    base = Path(os.path.abspath(root))
    target = Path(os.path.abspath(base / path))
    try:
        relative = target.relative_to(base)
    except ValueError:
        raise UnsafePathError(target, f"is outside {base}") from None
    current = base
    for part in relative.parts:
        current = current / part
        try:
            info = os.lstat(current)
        except FileNotFoundError:
            break
        if stat.S_ISLNK(info.st_mode):
            raise UnsafePathError(current, _LINK)
    return target


def open_for_write(path: str | Path, *, root: str | Path | None = None) -> BinaryIO:
    """`path` opened for writing from its start (created with mode 0o644 if absent,
    truncated if not), refusing a symbolic link, a hard-linked file (two names: writing
    would change the other one), anything but a regular file and, with `root`, a linked
    folder between `root` and it."""
    if root is not None:
        path = check_no_links_below(root, path)
    flags = os.O_WRONLY | os.O_CREAT | _NOFOLLOW | _NONBLOCK | _CLOEXEC
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        if os.path.islink(path):
            raise UnsafePathError(
                path, "is a symbolic link; refusing to write through it"
            ) from None
        raise UnsafePathError(path, f"cannot open for writing ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise UnsafePathError(path, "is not a regular file; refusing to write to it")
        if info.st_nlink > 1:
            raise UnsafePathError(path, "has another hard link; refusing to write through it")
        os.set_blocking(fd, True)
        os.ftruncate(fd, 0)
    except BaseException:
        os.close(fd)
        raise
    return os.fdopen(fd, "wb")


def write_bytes(path: str | Path, data: bytes, *, root: str | Path | None = None) -> None:
    """`data` written to `path` by `open_for_write`'s rules."""
    with open_for_write(path, root=root) as stream:
        stream.write(data)


def replace_file(path: str | Path, data: bytes, *, root: str | Path | None = None) -> None:
    """`data` as the file `path`, atomically: written to a new file beside it and renamed
    over it, so a link planted at `path` is replaced, never written through, and a reader
    sees the old file or the new one, never half of one."""
    target = check_no_links_below(root, path) if root is not None else Path(path)
    folder = target.parent
    fd, staging = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(staging, 0o644)
        os.replace(staging, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(staging)
        raise


def read_regular_file(path: str | Path, max_bytes: int) -> bytes:
    """The bytes of `path`, a regular file of at most `max_bytes` (a FIFO, a device or a
    directory is refused without blocking; a file that grows past the limit while read is
    refused too)."""
    file, size = open_regular_file(path)
    with file:
        if size > max_bytes:
            raise UnsafePathError(path, f"is larger than {max_bytes} bytes")
        try:
            data = file.read(max_bytes + 1)
        except OSError as exc:
            raise UnsafePathError(path, f"cannot read ({exc.strerror})") from None
    if len(data) > max_bytes:
        raise UnsafePathError(path, f"is larger than {max_bytes} bytes")
    return data


def open_regular_file(path: str | Path) -> tuple[BinaryIO, int]:
    """`path` opened for reading and its size [bytes], for a caller that streams a file
    too big to hold (a replayed log): a regular file only (a FIFO, a device or a directory
    is refused without blocking). The caller bounds what it reads by the size."""
    try:
        fd = os.open(path, os.O_RDONLY | _NONBLOCK | _CLOEXEC)
    except OSError as exc:
        raise UnsafePathError(path, f"cannot read ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise UnsafePathError(path, "is not a regular file")
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return os.fdopen(fd, "rb"), info.st_size
