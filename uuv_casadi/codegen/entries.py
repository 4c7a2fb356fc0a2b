"""The build cache's trust boundary: entry names, the only paths it touches, signed manifests.

Every compiled artefact lives in one folder of the cache root named ``<symbol>-<key>`` (a
symbol of ``[A-Za-z0-9_]``, the 16-hex-digit content key). `CacheRoot` is the one place
that creates, replaces or removes anything there: every path is checked to lie strictly
inside the resolved root first, so no name from a shipment, a manifest or a folder listing
can reach a file outside it (a symlink inside the root is removed as a link, never
followed). An entry is built in a staging folder named for its builder's host and pid
and published by one rename of the complete folder; a verified entry already there is
kept, so a process never loses the entry it verified to another's publish, and the
staging folders of dead builders are removed by the next build.

A manifest lists the SHA-256 of every file of its entry and is signed (HMAC-SHA256) with
this user's cache key, a random secret kept in ``$XDG_CONFIG_HOME/uuv_casadi`` (mode 0600),
not in the cache. An entry is loaded only if its signature and every listed hash verify:
a library or program edited in place, even with its manifest's hashes updated, or a
folder planted with a self-consistent manifest, is rebuilt, never loaded. Where that
folder cannot be written the key lives only in this process (every process then builds
its own entries); a key file that is there is checked (a regular file, small, this
user's, mode 0600) before it is read. Reading a manifest is total: any bytes give "not
verified".
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import functools
import hashlib
import hmac
import json
import os
import re
import secrets
import shutil
import socket
import stat
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from uuv_casadi.codegen.cache import build_root
from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.errors import UserError
from uuv_casadi.safe_files import read_regular_file, replace_file, write_bytes

MANIFEST = "manifest.json"
ENTRY_NAME = re.compile(r"(?P<symbol>[A-Za-z0-9_]+)-(?P<key>[0-9a-f]{16})")
#: A file of a shipped entry: plain names only (no separator, no leading dot).
FILE_NAME = re.compile(r"[A-Za-z0-9_]+(?:\.[A-Za-z0-9_]+)*")
_SHA256 = re.compile(r"[0-9a-f]{64}")
_KEY_FILE = "cache-signing.key"
#: Longest signing-key file read (64 hex digits and a newline fit many times over).
KEY_MAX_BYTES = 256
#: A staging folder is ``.<symbol>-stage-<host>-<pid>-<random>``: its builder's host and pid.
STAGING_NAME = re.compile(
    r"\.(?P<symbol>[A-Za-z0-9_]+)-stage-(?P<host>[A-Za-z0-9_]*)-(?P<pid>[0-9]+)-[A-Za-z0-9_]+"
)
#: A staging folder older than this (s) is removed whatever its pid says (a reused pid, or
#: a builder on another host sharing the cache).
STAGING_MAX_AGE_S = 24 * 3600.0
_HOST = re.sub(r"[^A-Za-z0-9_]", "_", socket.gethostname())[:32]
_PUBLISH_LOCK = ".publish.lock"


def split_entry_name(name: object) -> tuple[str, str]:
    """(symbol, key) of a cache folder name; CodegenError unless it is `<symbol>-<key>`."""
    match = ENTRY_NAME.fullmatch(name) if isinstance(name, str) else None
    if match is None:
        raise CodegenError(f"not a cache entry name: {name!r} (expected <symbol>-<16 hex>)")
    return match["symbol"], match["key"]


def entry_name(symbol: str, key: str) -> str:
    name = f"{symbol}-{key}"
    split_entry_name(name)
    return name


@dataclass(frozen=True)
class CacheRoot:
    """The resolved cache root and the only file operations the cache performs in it."""

    path: Path

    @classmethod
    def open(cls, root: Path | None = None) -> CacheRoot:
        """`root` (default `build_root()`), created if missing, with symlinks resolved."""
        root = root or build_root()
        try:
            root.mkdir(parents=True, exist_ok=True)
            return cls(root.resolve(strict=True))
        except OSError as exc:
            raise CodegenError(
                f"cannot create the solver cache in {root} ({exc.strerror})"
            ) from None

    def entry(self, name: str) -> Path:
        """The folder of entry `name` (validated: `<symbol>-<key>`)."""
        split_entry_name(name)
        return self.path / name

    def staging(self, symbol: str) -> Path:
        """A new private folder inside the root to build or unpack an entry in, named for
        this builder's host and pid; staging folders of dead builders are removed first."""
        split_entry_name(f"{symbol}-{'0' * 16}")
        self.remove_dead_staging()
        try:
            # "-": CasADi rejects a path containing "<symbol>.c"
            prefix = f".{symbol}-stage-{_HOST}-{os.getpid()}-"
            return Path(tempfile.mkdtemp(prefix=prefix, dir=self.path))
        except OSError as exc:
            raise CodegenError(f"cannot write the solver cache {self.path} ({exc})") from None

    def remove_dead_staging(self, max_age_s: float = STAGING_MAX_AGE_S) -> list[Path]:
        """Remove this user's staging folders whose builder is dead (its pid, on this host,
        is no process) or that are older than `max_age_s`; returns those removed. A
        builder killed mid-build (SIGKILL, power loss) leaves its folder to the next run."""
        removed = []
        try:
            names = os.listdir(self.path)
        except OSError:
            return removed
        now = time.time()
        for name in names:
            match = STAGING_NAME.fullmatch(name)
            if match is None:
                continue
            path = self.path / name
            try:
                info = os.lstat(path)
            except OSError:
                continue
            if info.st_uid != os.getuid():
                continue
            dead = match["host"] == _HOST and not _alive(int(match["pid"]))
            if dead or now - info.st_mtime > max_age_s:
                with contextlib.suppress(CodegenError):
                    self.remove(path)
                    removed.append(path)
        return removed

    def check_inside(self, path: Path) -> Path:
        """`path` if it lies strictly inside the root (its last component not followed);
        else CodegenError, before anything is touched."""
        parent = Path(os.path.realpath(path.parent))
        if path.name in ("", ".", "..") or not (
            parent == self.path or parent.is_relative_to(self.path)
        ):
            raise CodegenError(f"refusing to touch {path}: it is outside the cache {self.path}")
        return parent / path.name

    def remove(self, path: Path) -> None:
        """Remove a file, a symlink (not its target) or a folder inside the root."""
        path = self.check_inside(path)
        try:
            if path.is_symlink() or path.is_file():
                path.unlink()
            elif path.is_dir():
                shutil.rmtree(path)
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise CodegenError(f"cannot remove {path} from the cache ({exc})") from None

    def publish(self, staging: Path, folder: Path, verified: Callable[[], bool]) -> bool:
        """Put a complete staging folder in the place of entry `folder` by one rename;
        returns False if an entry that `verified` accepts is there already: it is kept
        (a reader that verified it never loses it) and `staging` is left to the caller
        to remove. An entry there that does not verify (stale, partial, a planted link or
        file) is moved aside and removed, under the root's lock, so two builders never
        both replace it."""
        staging, folder = self.check_inside(staging), self.check_inside(folder)
        if self._rename_into(staging, folder):
            return True
        with self._lock():
            if verified():
                return False
            symbol, _ = split_entry_name(folder.name)
            aside = self.path / f".{symbol}-stage-{_HOST}-{os.getpid()}-{secrets.token_hex(6)}"
            with contextlib.suppress(FileNotFoundError):
                os.rename(folder, aside)
            self.remove(aside)
            if self._rename_into(staging, folder):
                return True
        raise CodegenError(f"cannot publish {folder}: something keeps replacing it")

    @staticmethod
    def _rename_into(staging: Path, folder: Path) -> bool:
        """True if `staging` became `folder` (absent, or an empty folder); False if
        something is there."""
        try:
            os.rename(staging, folder)
        except OSError as exc:
            if exc.errno in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
                return False
            raise CodegenError(f"cannot write the solver cache {folder} ({exc})") from None
        return True

    @contextlib.contextmanager
    def _lock(self) -> Iterator[None]:
        """The root's publish lock (`flock` on a file opened without following a link)."""
        lock = self.path / _PUBLISH_LOCK
        flags = os.O_RDONLY | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
        try:
            fd = os.open(lock, flags, 0o644)
        except OSError:
            self.remove(lock)  # a planted link or folder: removed as itself, not followed
            try:
                fd = os.open(lock, flags, 0o644)
            except OSError as exc:
                raise CodegenError(f"cannot lock the solver cache {lock} ({exc})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            os.close(fd)

    def write_log(self, name: str, data: bytes) -> Path:
        """`data` as the file `name` in the root (a failed build's log), replacing whatever
        is there by a rename: a link planted at that name is replaced, never written
        through."""
        path = self.check_inside(self.path / name)
        replace_file(path, data)
        return path


def _alive(pid: int) -> bool:
    """True if `pid` is a process of this host that has not exited (a zombie has)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OverflowError, ValueError):
        return False
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state not in ("Z", "X")


@dataclass(frozen=True)
class ShippedEntry:
    """A cache entry in transit: its files by name and the SHA-256 of each as the parent
    recorded them when it built (or verified) the entry."""

    files: dict[str, bytes]
    sha256: dict[str, str]


def regular_file(path: Path) -> bool:
    """True for a regular file that is not a symlink."""
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def tree_sha256(folder: Path) -> dict[str, str]:
    """SHA-256 of every regular file under `folder` (not the manifest), by relative path."""
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if regular_file(p) and p.relative_to(folder).as_posix() != MANIFEST
    }


def write_manifest(folder: Path, symbol: str, key: str, files: dict[str, str]) -> None:
    """The signed manifest of an entry built or installed in `folder`."""
    record = {"symbol": symbol, "key": key, "files": dict(sorted(files.items()))}
    signed = {**record, "signature": _sign(record)}
    write_bytes(folder / MANIFEST, json.dumps(signed, indent=2).encode(), root=folder)


def verified_files(folder: Path, symbol: str, key: str) -> dict[str, str] | None:
    """The entry's file hashes if `folder` (not a symlink) holds a manifest signed by this
    user for exactly this symbol and key and every file it lists is a regular file with
    that hash; None otherwise (whatever the manifest holds)."""
    try:
        if folder.is_symlink() or not regular_file(folder / MANIFEST):
            return None
        manifest = json.loads((folder / MANIFEST).read_bytes())
        if not isinstance(manifest, dict) or set(manifest) != {
            "symbol", "key", "files", "signature"
        }:  # fmt: skip
            return None
        files, signature = manifest["files"], manifest["signature"]
        if not (
            isinstance(files, dict)
            and isinstance(signature, str)
            and all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())
        ):
            return None
        record = {"symbol": symbol, "key": key, "files": files}
        if not (
            manifest["symbol"] == symbol
            and manifest["key"] == key
            and hmac.compare_digest(signature, _sign(record))
        ):
            return None
        for relative, digest in files.items():
            path = folder / relative
            if (
                ".." in Path(relative).parts
                or Path(relative).is_absolute()
                or path.parent.is_symlink()
                or not regular_file(path)
                or hashlib.sha256(path.read_bytes()).hexdigest() != digest
            ):
                return None
    except (OSError, ValueError, TypeError, RecursionError):
        return None
    return files


def check_shipped(name: str, files: object, sha256: object, required: tuple[str, ...]) -> None:
    """Validate a shipped entry before anything is written: plain file names, bytes whose
    SHA-256 is what the parent recorded, the files the entry needs; one-line CodegenError."""
    if not isinstance(files, dict) or not isinstance(sha256, dict) or set(files) != set(sha256):
        raise CodegenError(f"the shipped entry {name!r} is malformed (files and hashes differ)")
    for file_name, data in files.items():
        if (
            not isinstance(file_name, str)
            or not FILE_NAME.fullmatch(file_name)
            or file_name == MANIFEST
        ):
            raise CodegenError(f"the shipped entry {name!r} has a bad file name {file_name!r}")
        digest = sha256[file_name]
        if (
            not isinstance(data, bytes)
            or not isinstance(digest, str)
            or not _SHA256.fullmatch(digest)
        ):
            raise CodegenError(f"the shipped entry {name!r} is malformed at {file_name!r}")
        if hashlib.sha256(data).hexdigest() != digest:
            raise CodegenError(
                f"the shipped entry {name!r} does not verify: {file_name} differs from what "
                "the parent built (corrupt in transit?)"
            )
    missing = [f for f in required if f not in files]
    if missing:
        raise CodegenError(f"the shipped entry {name!r} lacks {', '.join(missing)}")


def _sign(record: dict) -> str:
    text = json.dumps(record, sort_keys=True, separators=(",", ":"))
    return hmac.new(_signing_key(), text.encode(), hashlib.sha256).hexdigest()


@functools.cache
def _signing_key() -> bytes:
    """This user's cache key (created once, 0600), or a per-process key if it cannot be
    kept; an existing key file is checked before it is read (`_read_key`)."""
    config = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    path = config / "uuv_casadi" / _KEY_FILE
    try:
        if not os.path.lexists(path):
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd, partial = tempfile.mkstemp(dir=path.parent, prefix=".key-")
            try:
                with os.fdopen(fd, "w") as handle:
                    handle.write(os.urandom(32).hex())
                os.link(partial, path)  # atomic, and the first of two racing processes wins
            except FileExistsError:
                pass
            finally:
                os.unlink(partial)
    except OSError:
        return os.urandom(32)
    return _read_key(path)


def _read_key(path: Path) -> bytes:
    """The 32-byte key in `path`, after checking, without opening it, that it is a regular
    file of at most `KEY_MAX_BYTES`, owned by this user and private (no group or other
    bits): a FIFO never blocks, a device is never read; else a one-line CodegenError."""
    rule = "it must be a regular file of 64 hex digits, yours, mode 0600; delete it for a new key"

    def refuse(why: str) -> CodegenError:
        return CodegenError(f"the cache's signing key {path} {why}; {rule}")

    try:
        info = os.stat(path)
    except OSError as exc:
        raise refuse(f"cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        raise refuse("is not a regular file")
    if info.st_size > KEY_MAX_BYTES:
        raise refuse(f"is {info.st_size} bytes long")
    if info.st_uid != os.getuid():
        raise refuse(f"is owned by uid {info.st_uid}")
    if info.st_mode & 0o077:
        raise refuse(f"has mode {stat.S_IMODE(info.st_mode):04o}")
    try:
        text = read_regular_file(path, KEY_MAX_BYTES).decode("ascii").strip()
        key = bytes.fromhex(text)
    except UserError as exc:
        raise refuse(f"cannot be read ({getattr(exc, 'reason', exc)})") from None
    except ValueError:  # UnicodeDecodeError included
        key = b""
    if len(key) != 32:
        raise refuse("is not 64 hex digits")
    return key
