"""The build cache under concurrency, kills and planted files: a reader never loses the
entry it verified while other processes publish the same one, two builders of one entry
both succeed, a builder killed mid-build leaves its staging folder only until the next
build, a failed compile's log never goes through a planted link, and the signing key is
checked (regular, size, owner, mode) before a byte of it is read."""

from __future__ import annotations

import contextlib
import os
import resource
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from uuv_casadi.codegen import compiled, entries
from uuv_casadi.codegen.compiled import compiled_function
from uuv_casadi.codegen.compiler import CodegenError, compiler_available
from uuv_casadi.codegen.entries import CacheRoot

pytestmark = pytest.mark.skipif(not compiler_available(), reason="no C compiler on PATH")

ROOT = Path(__file__).resolve().parents[1]
PROBE = """
import casadi as ca
def probe(name):
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [2 * x + 1])
"""


def _probe(name: str) -> ca.Function:
    """A tiny numeric Function: compiles in a fraction of a second."""
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [2 * x + 1])


def _python(script: str, *args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", PROBE + script, *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def _staging(root: Path) -> list[str]:
    """The staging folders in the cache `root` (hidden folders: builds in progress)."""
    return sorted(p.name for p in root.iterdir() if p.name.startswith(".") and p.is_dir())


@pytest.fixture
def root(tmp_path, monkeypatch) -> Path:
    root = tmp_path / "cache"
    monkeypatch.setenv("UUV_CASADI_BUILD_DIR", str(root))
    return root


REPUBLISH = """
import shutil, sys, time
from pathlib import Path
from uuv_casadi.codegen.compiled import _verified_library
from uuv_casadi.codegen.entries import CacheRoot
root, name, source, seconds = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3]), float(sys.argv[4])
symbol, key = name.rsplit("-", 1)
cache = CacheRoot.open(root)
folder = cache.entry(name)
print("ready", flush=True)
end, published = time.monotonic() + seconds, 0
while time.monotonic() < end:
    staging = cache.staging(symbol)
    for path in source.iterdir():
        shutil.copy(path, staging / path.name)
    verified = lambda: _verified_library(folder, symbol, key) is not None  # noqa: E731
    published += cache.publish(staging, folder, verified)
    cache.remove(staging)
print(published)
"""


def test_a_reader_never_loses_the_entry_it_verified(root, tmp_path, monkeypatch):
    """Another process publishes complete copies of the same entry as fast as it can (a
    second builder that finished after the first): before, the reader's verified folder
    was removed under it (`cannot load`, `not usable after a rebuild`, rebuilds); now the
    existing entry is kept, so the reader loads it every time and never rebuilds."""
    function = _probe("race_reader")
    _, library = compiled_function(function)
    pristine = tmp_path / "pristine"
    shutil.copytree(library.parent, pristine)
    inode = os.stat(library).st_ino
    builds = []
    real_build = compiled._build
    monkeypatch.setattr(compiled, "_build", lambda *a: (builds.append(a), real_build(*a)))
    writer = _python(REPUBLISH, str(root), library.parent.name, str(pristine), "2")
    assert writer.stdout.readline() == "ready\n"
    errors, reads = [], 0
    while writer.poll() is None:
        try:
            loaded, _ = compiled_function(function)
            np.testing.assert_array_equal(np.array(loaded(np.ones(3))).ravel(), [3, 3, 3])
        except CodegenError as exc:
            errors.append(str(exc))
        reads += 1
    out, err = writer.communicate()
    assert writer.returncode == 0, err
    assert errors == [] and builds == [] and reads > 10
    assert int(out) == 0  # every publish kept the entry there
    assert os.stat(library).st_ino == inode and _staging(root) == []


BUILD = """
import sys, time
from pathlib import Path
import numpy as np
from uuv_casadi.codegen.compiled import compiled_function
go = Path(sys.argv[1])
while not go.exists():
    time.sleep(0.001)
for name in sys.argv[2:]:
    function, library = compiled_function(probe(name))
    assert list(np.array(function(np.ones(3))).ravel()) == [3, 3, 3]
    print(library, flush=True)
"""


def test_two_processes_building_one_entry_at_once(root, tmp_path):
    """Two processes released together build the same three entries: both load every one
    (the same folder), and no staging folder is left."""
    go = tmp_path / "go"
    names = [f"race_pair_{i}" for i in range(3)]
    builders = [_python(BUILD, str(go), *names) for _ in range(2)]
    time.sleep(1.0)  # both imported and waiting
    go.touch()
    outputs = []
    for builder in builders:
        out, err = builder.communicate(timeout=120)
        assert builder.returncode == 0, err[-2000:]
        outputs.append(out.split())
    assert outputs[0] == outputs[1] and len(outputs[0]) == 3
    assert _staging(root) == []


SLOW_CC = """#!/bin/sh
touch "{marker}"
exec sleep 60
"""

KILLED = """
import sys
from uuv_casadi.codegen.compiled import compiled_function
compiled_function(probe("race_killed"))
"""


def test_a_builder_killed_mid_build_leaves_staging_only_until_the_next_build(
    root, tmp_path, monkeypatch
):
    marker = tmp_path / "compiling"
    slow = tmp_path / "slow-cc"
    slow.write_text(SLOW_CC.format(marker=marker))
    slow.chmod(0o755)
    env = {**os.environ, "CC": str(slow)}
    builder = _python(KILLED, env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not marker.exists():
            assert builder.poll() is None and time.monotonic() < deadline, builder.stderr.read()
            time.sleep(0.01)
        os.killpg(builder.pid, signal.SIGKILL)  # the builder and its compiler, mid-compile
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(builder.pid, signal.SIGKILL)
        builder.communicate()
    left = _staging(root)
    assert len(left) == 1 and f"-{builder.pid}-" in left[0]
    _, library = compiled_function(_probe("race_killed"))  # the next build, with cc
    assert _staging(root) == [] and library.is_file()


def test_staging_of_live_builders_is_kept_and_old_or_dead_is_removed(root):
    cache = CacheRoot.open(root)
    host = entries._HOST
    dead_pid = subprocess.Popen(["true"])
    dead_pid.wait()
    folders = {
        "dead": f".probe-stage-{host}-{dead_pid.pid}-abc",
        "alive": f".probe-stage-{host}-{os.getpid()}-abc",
        "alive but old": f".probe-stage-{host}-{os.getpid()}-old",
        "another host": f".probe-stage-elsewhere_{host}-{dead_pid.pid}-abc",
        "not staging": ".probe-notes",
    }
    for name in folders.values():
        (root / name).mkdir()
        (root / name / "probe.c").write_text("int x;\n")
    two_days_ago = time.time() - 2 * 24 * 3600
    os.utime(root / folders["alive but old"], (two_days_ago, two_days_ago))
    mine = cache.staging("probe")
    kept = {p.name for p in root.iterdir()} - {mine.name}
    assert kept == {folders[k] for k in ("alive", "another host", "not staging")}


FAILING_CC = """#!/bin/sh
echo "error: {text}"
exit 1
"""


@pytest.mark.parametrize("link", ["symbolic", "hard"])
def test_a_failed_compile_log_replaces_a_planted_link(root, tmp_path, monkeypatch, link):
    outside = tmp_path / "outside.txt"
    outside.write_text("keep me\n")
    failing = tmp_path / "failing-cc"
    monkeypatch.setenv("CC", str(failing))
    for attempt in ("first", "second"):
        failing.write_text(FAILING_CC.format(text=attempt))
        failing.chmod(0o755)
        with pytest.raises(CodegenError, match=r"failed \(exit 1\); see .*\.build\.log$") as info:
            compiled_function(_probe("race_log"))
        assert "\n" not in str(info.value)
        log = Path(str(info.value).rsplit("see ", 1)[1])
        assert log.parent == root.resolve() and f"error: {attempt}" in log.read_text()
        if attempt == "first":  # plant a link where the next failure's log goes
            log.unlink()
            if link == "symbolic":
                log.symlink_to(outside)
            else:
                os.link(outside, log)
    assert outside.read_text() == "keep me\n" and os.stat(outside).st_nlink == 1
    assert not log.is_symlink() and _staging(root) == []


@pytest.fixture
def key_home(tmp_path, monkeypatch):
    """A fresh $XDG_CONFIG_HOME: the signing key is read again from there (and from the
    real one after the test)."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    entries._signing_key.cache_clear()
    yield tmp_path / "config" / "uuv_casadi" / "cache-signing.key"
    entries._signing_key.cache_clear()


@contextlib.contextmanager
def _within(seconds: int, more_bytes: int = 256 << 20):
    """Fail instead of hanging or exhausting memory (a FIFO's read blocks forever,
    /dev/zero's fills memory): an alarm, and the address space capped at its current size
    plus `more_bytes`."""

    def timeout(*_):
        raise AssertionError(f"blocked for {seconds} s")

    pages = int(Path("/proc/self/statm").read_text().split()[0])
    limits = resource.getrlimit(resource.RLIMIT_AS)
    cap = pages * resource.getpagesize() + more_bytes
    previous = signal.signal(signal.SIGALRM, timeout)
    signal.alarm(seconds)
    resource.setrlimit(resource.RLIMIT_AS, (cap, limits[1]))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, limits)
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_the_signing_key_is_created_private_and_read_back(key_home):
    key = entries._signing_key()
    assert len(key) == 32 and stat.S_IMODE(os.stat(key_home).st_mode) == 0o600
    entries._signing_key.cache_clear()
    assert entries._signing_key() == key


def _plant(kind: str, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if kind == "fifo":
        os.mkfifo(path, 0o600)
    elif kind == "/dev/zero":
        path.symlink_to("/dev/zero")
    elif kind == "too big":
        path.write_bytes(b"0" * (1 << 20))
        path.chmod(0o600)
    elif kind == "mode 0644":
        path.write_text(os.urandom(32).hex())
        path.chmod(0o644)
    elif kind == "not hex":
        path.write_text("z" * 64)
        path.chmod(0o600)
    elif kind == "a folder":
        path.mkdir()


BAD_KEYS = {
    "fifo": "is not a regular file",
    "/dev/zero": "is not a regular file",
    "too big": "is 1048576 bytes long",
    "mode 0644": "has mode 0644",
    "not hex": "is not 64 hex digits",
    "a folder": "is not a regular file",
}


@pytest.mark.parametrize("kind", BAD_KEYS)
def test_a_bad_signing_key_is_refused_in_one_line_without_blocking(key_home, root, kind):
    _plant(kind, key_home)
    with _within(5), pytest.raises(CodegenError) as info:
        compiled_function(_probe("race_key"))
    message = str(info.value)
    assert "\n" not in message and str(key_home) in message and BAD_KEYS[kind] in message
    assert _staging(root) == []


@pytest.mark.skipif(os.getuid() != 0, reason="needs root to give the key to another user")
def test_a_signing_key_of_another_user_is_refused(key_home):
    key_home.parent.mkdir(parents=True)
    key_home.write_text(os.urandom(32).hex())
    key_home.chmod(0o600)
    os.chown(key_home, 12345, 12345)
    with pytest.raises(CodegenError, match="is owned by uid 12345"):
        entries._signing_key()


def test_an_entry_vanishing_between_verification_and_load_is_found_again(root, monkeypatch):
    """Someone removes the verified folder just before the load (a cache cleared by hand,
    a stale copy moved aside): the load looks the entry up once more and builds it."""
    function = _probe("race_vanish")
    compiled_function(function)
    real_load, loads = compiled._load, []

    def load(symbol, library):
        loads.append(library)
        if len(loads) == 1:
            shutil.rmtree(library.parent)
        return real_load(symbol, library)

    monkeypatch.setattr(compiled, "_load", load)
    loaded, library = compiled_function(function)
    np.testing.assert_array_equal(np.array(loaded(np.ones(3))).ravel(), [3, 3, 3])
    assert loads == [library, library] and library.is_file()
