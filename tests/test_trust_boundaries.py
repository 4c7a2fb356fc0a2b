"""The build cache's trust boundary: no name from a shipment, a manifest or a folder can make
the cache touch a file outside its root, nothing it did not build or verify is loaded, and
every malformed shipment is one line that leaves nothing behind."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import given, settings

from uuv_casadi.campaign.shipment import Shipment, unpack
from uuv_casadi.codegen import entries
from uuv_casadi.codegen.compiled import cache_entry, compiled_function, install_cache_entry
from uuv_casadi.codegen.compiler import CodegenError, compiler_available
from uuv_casadi.codegen.controller_export import (
    PROGRAM_PATH,
    install_sil_program,
    shipped_sil_program,
    sil_program,
)
from uuv_casadi.codegen.entries import MANIFEST, CacheRoot, ShippedEntry, verified_files
from uuv_casadi.model.plant import build_plant
from uuv_casadi.simulation.plant_integrator import PlantIntegrator

pytestmark = pytest.mark.skipif(not compiler_available(), reason="no C compiler on PATH")

BAD_NAMES = ("..", ".", "", "/abs", "a/b", "../x", "x-0123456789abcdef/..", "short-abc", "-" * 5)


def _probe(name: str = "trust_probe") -> ca.Function:
    """A tiny numeric Function: compiles in well under a second."""
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [2 * x + 1])


def _snapshot(folder: Path) -> dict[str, bytes | str]:
    """Every path under `folder` with its bytes (files) or link target (symlinks)."""
    out: dict[str, bytes | str] = {}
    for p in sorted(folder.rglob("*")):
        key = str(p.relative_to(folder))
        out[key] = os.readlink(p) if p.is_symlink() else p.read_bytes() if p.is_file() else "dir"
    return out


@pytest.fixture
def layout(tmp_path, monkeypatch):
    """A cache root at parent/root with canaries beside it; every rmtree, unlink, remove,
    rmdir, rename and replace is recorded (and still done)."""
    entries._signing_key()  # the key file exists before anything is recorded
    parent = tmp_path / "parent"
    root = parent / "root"
    (parent / "beside").mkdir(parents=True)
    (parent / "canary.txt").write_text("keep me")
    (parent / "beside" / "canary.txt").write_text("keep me too")
    monkeypatch.setenv("UUV_CASADI_BUILD_DIR", str(root))
    touched: list[Path] = []

    def recording(module, name):
        real = getattr(module, name)

        def wrapper(path, *args, **kwargs):
            if kwargs.get("dir_fd") is None:  # with dir_fd: rmtree inside a checked tree
                touched.append(Path(path))
                if args and isinstance(args[0], str | os.PathLike):
                    touched.append(Path(args[0]))
            return real(path, *args, **kwargs)

        monkeypatch.setattr(module, name, wrapper)

    for module, name in ((shutil, "rmtree"), (os, "unlink"), (os, "remove"), (os, "rmdir"),
                         (os, "rename"), (os, "replace")):  # fmt: skip
        recording(module, name)
    before = _snapshot(parent)
    roots = [root]  # a test may add another cache (a worker's)
    yield root, roots
    after = _snapshot(parent)
    outside = {k: v for k, v in after.items() if not k.startswith("root")}
    assert outside == {k: v for k, v in before.items() if not k.startswith("root")}
    real_roots = [Path(os.path.realpath(r)) for r in roots]
    for path in touched:
        resolved = Path(os.path.realpath(path.parent)) / path.name
        assert any(resolved.is_relative_to(r) and resolved != r for r in real_roots), path


def _fail(call, match: str):
    with pytest.raises(CodegenError, match=match) as info:
        call()
    assert "\n" not in str(info.value)


@pytest.mark.usefixtures("layout")
def test_the_dotdot_shipment_of_the_report_touches_nothing():
    _fail(lambda: unpack(Shipment(None, {"..": {"manifest.json": b'{"symbol": ""}'}})),
          r"not a cache entry name: '\.\.'")  # fmt: skip


@pytest.mark.parametrize("name", BAD_NAMES)
def test_no_bad_entry_name_reaches_the_file_system(layout, name):
    entry = ShippedEntry({"x.c": b"int x;"}, {"x.c": hashlib.sha256(b"int x;").hexdigest()})
    _fail(lambda: unpack(Shipment(None, {name: entry})), "not a cache entry name")
    _fail(lambda: unpack(Shipment(None, {}, {name: entry})), "not a cache entry name")
    _fail(lambda: install_sil_program(name, entry), "not a cache entry name")


def _good_entry() -> tuple[str, ShippedEntry]:
    _, library = compiled_function(_probe())
    return library.parent.name, cache_entry(library)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _malformed(name: str, good: ShippedEntry) -> dict[str, object]:
    lib = next(f for f in good.files if f.endswith(".so"))
    files, sha = good.files, good.sha256
    return {
        "a plain dict": {"manifest.json": b'{"symbol": ""}'},
        "files not a dict": ShippedEntry([1, 2], sha),  # type: ignore[arg-type]
        "hashes missing": ShippedEntry(files, {}),
        "a hash not hex": ShippedEntry(files, {**sha, lib: "zz" * 32}),
        "bytes not bytes": ShippedEntry({**files, lib: "text"}, sha),  # type: ignore[dict-item]
        "a manifest shipped": ShippedEntry(
            {**files, MANIFEST: b"[]"}, {**sha, MANIFEST: _sha(b"[]")}
        ),
        "a file named ..": ShippedEntry({**files, "..": b""}, {**sha, "..": _sha(b"")}),
        "a file in a folder": ShippedEntry(
            {**files, "../evil.c": b""}, {**sha, "../evil.c": _sha(b"")}
        ),
        "a hidden file": ShippedEntry({**files, ".x": b""}, {**sha, ".x": _sha(b"")}),
        "no library": ShippedEntry(
            {k: v for k, v in files.items() if k != lib}, {k: v for k, v in sha.items() if k != lib}
        ),
        "altered library": ShippedEntry({**files, lib: files[lib] + b"\0"}, sha),
        "altered and rehashed, not ELF": ShippedEntry(
            {**files, lib: b"not an ELF"}, {**sha, lib: _sha(b"not an ELF")}
        ),
    }


def test_every_malformed_shipment_is_one_line_and_leaves_nothing(layout, tmp_path):
    _, roots = layout
    name, good = _good_entry()
    other = tmp_path / "worker"
    roots.append(other)
    for what, entry in _malformed(name, good).items():
        _fail(lambda entry=entry: install_cache_entry(name, entry, other), ".+")
        assert list(other.iterdir()) == [], what  # no staging folder, no partial entry
    assert install_cache_entry(name, good, other).name == name


@given(st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(),
    lambda inner: st.lists(inner) | st.dictionaries(st.text(), inner),
    max_leaves=20,
))  # fmt: skip
@settings(max_examples=200, deadline=None)
def test_reading_any_manifest_is_total(tmp_path_factory, value):
    folder = tmp_path_factory.mktemp("manifest")
    (folder / MANIFEST).write_text(json.dumps(value))
    assert verified_files(folder, "x", "0" * 16) is None
    (folder / MANIFEST).write_bytes(os.urandom(64))
    assert verified_files(folder, "x", "0" * 16) is None


def _tamper_and_rehash(library: Path) -> bytes:
    """Append bytes to a cached library (a new inode) and update its manifest's hash to
    match, as an attacker who can write the cache would; returns the original bytes."""
    original = library.read_bytes()
    library.unlink()
    library.write_bytes(original + b"tampered")
    manifest = json.loads((library.parent / MANIFEST).read_text())
    manifest["files"][library.name] = _sha(library.read_bytes())
    (library.parent / MANIFEST).write_text(json.dumps(manifest))
    return original


@pytest.mark.usefixtures("layout")
def test_a_library_altered_with_its_manifest_updated_is_rebuilt():
    _, library = compiled_function(_probe())
    original = _tamper_and_rehash(library)
    function, again = compiled_function(_probe())
    assert again == library and again.read_bytes() == original
    np.testing.assert_array_equal(np.array(function(np.ones(3))).ravel(), [3, 3, 3])


def _planted_library(folder: Path, symbol: str, marker: Path) -> None:
    """A library whose constructor writes `marker`, with a self-consistent manifest that
    is signed by another key."""
    source = folder / f"{symbol}.c"
    source.write_text(
        "#include <stdio.h>\n"
        f'__attribute__((constructor)) static void planted(void) {{ fopen("{marker}", "w"); }}\n'
    )
    subprocess.run(["cc", "-shared", "-fPIC", str(source), "-o", str(folder / f"lib{symbol}.so")],
                   check=True)  # fmt: skip
    files = {p.name: _sha(p.read_bytes()) for p in folder.iterdir()}
    record = {"symbol": symbol, "key": folder.name.rsplit("-", 1)[1], "files": files}
    forged = {**record, "signature": "0" * 64}
    (folder / MANIFEST).write_text(json.dumps(forged))


@pytest.mark.usefixtures("layout")
def test_a_planted_library_never_runs_its_constructor(tmp_path):
    _, library = compiled_function(_probe())
    folder = library.parent
    shutil.rmtree(folder)
    folder.mkdir()
    marker = tmp_path / "constructor-ran"
    _planted_library(folder, "trust_probe", marker)
    function, _ = compiled_function(_probe())
    assert not marker.exists()
    np.testing.assert_array_equal(np.array(function(np.ones(3))).ravel(), [3, 3, 3])
    assert verified_files(folder, "trust_probe", folder.name.rsplit("-", 1)[1]) is not None


def test_symlinks_inside_the_root_are_never_followed(layout, tmp_path):
    root, _ = layout
    _, library = compiled_function(_probe())
    folder, genuine = library.parent, library.read_bytes()
    outside = root.parent / "beside"
    # the entry is a symlink to a folder outside: replaced by a real folder, outside intact
    shutil.rmtree(folder)
    folder.symlink_to(outside, target_is_directory=True)
    _, again = compiled_function(_probe())
    assert not folder.is_symlink() and again.read_bytes() == genuine
    # the library is a symlink to a file outside: not loaded, the link replaced
    library.unlink()
    library.symlink_to(outside / "canary.txt")
    manifest = json.loads((folder / MANIFEST).read_text())
    manifest["files"][library.name] = _sha((outside / "canary.txt").read_bytes())
    (folder / MANIFEST).write_text(json.dumps(manifest))
    _, again = compiled_function(_probe())
    assert not again.is_symlink() and again.read_bytes() == genuine
    # staging a shipment over a symlinked entry removes the link only
    name, entry = folder.name, cache_entry(again)
    shutil.rmtree(folder)
    folder.symlink_to(outside, target_is_directory=True)
    assert install_cache_entry(name, entry).is_dir() and not folder.is_symlink()


def test_a_symlinked_cache_root_works_inside_its_target(tmp_path, monkeypatch):
    target = tmp_path / "real-cache"
    target.mkdir()
    (tmp_path / "canary.txt").write_text("keep me")
    link = tmp_path / "cache-link"
    link.symlink_to(target, target_is_directory=True)
    monkeypatch.setenv("UUV_CASADI_BUILD_DIR", str(link))
    _, library = compiled_function(_probe())
    assert library.parent.parent == target.resolve()
    cache = CacheRoot.open()
    _fail(lambda: cache.remove(tmp_path / "canary.txt"), "outside the cache")
    _fail(lambda: cache.remove(link), "outside the cache")
    _fail(lambda: cache.remove(link / ".."), "outside the cache")
    assert (tmp_path / "canary.txt").read_text() == "keep me" and link.is_symlink()


@pytest.mark.slow
def test_an_altered_sil_program_is_never_run(scenario, qp_solvers, tmp_path, monkeypatch):
    """A verified `uuv_sil` build copied elsewhere is found there without a compiler; the
    same copy with its program altered and the manifest rehashed is not (it would need a
    rebuild), and a shipped program whose bytes differ from the parent's hash is refused."""
    program = sil_program(qp_solvers, scenario.vehicle, scenario.mpc.with_lag, "paper")
    shipped = shipped_sil_program(program)
    name = program.parents[1].name
    monkeypatch.setenv("PATH", "")
    for what in ("intact", "altered"):
        root = tmp_path / what
        shutil.copytree(program.parents[1], root / name, symlinks=True)
        monkeypatch.setenv("UUV_CASADI_BUILD_DIR", str(root))
        if what == "altered":
            copy = root / name / PROGRAM_PATH
            copy.write_bytes(copy.read_bytes() + b"\0")
            manifest = json.loads((root / name / MANIFEST).read_text())
            manifest["files"][PROGRAM_PATH] = _sha(copy.read_bytes())
            (root / name / MANIFEST).write_text(json.dumps(manifest))
            _fail(lambda: sil_program(qp_solvers, scenario.vehicle, scenario.mpc.with_lag, "x"),
                  "no C compiler")  # fmt: skip
        else:
            again = sil_program(qp_solvers, scenario.vehicle, scenario.mpc.with_lag, "x")
            assert again == root / name / PROGRAM_PATH
    data = shipped.files["uuv_sil"]
    altered = ShippedEntry({"uuv_sil": data + b"\0"}, shipped.sha256)
    _fail(lambda: install_sil_program(name, altered, tmp_path / "worker"), "does not verify")
    assert list((tmp_path / "worker").iterdir()) == []
    installed = install_sil_program(name, shipped, tmp_path / "worker")
    assert installed.read_bytes() == data and os.access(installed, os.X_OK)


@pytest.mark.slow
@pytest.mark.usefixtures("layout")
def test_an_altered_plant_grid_is_rebuilt(vehicle):
    """The plant's compiled grid (what every run with the C backend loads): its library
    altered with the manifest rehashed is rebuilt, and the rebuilt grid steps like the VM."""
    plant = build_plant(vehicle)
    integrator = PlantIntegrator(plant, compiled=True)
    integrator.grid_function(0.1, 1)
    library = integrator.libraries()[0]
    original = _tamper_and_rehash(library)
    again = PlantIntegrator(plant, compiled=True)
    x, thrust = np.zeros(plant.n_states), np.full(plant.n_thrusters, 50.0)
    stepped = again.advance(x, thrust, thrust, np.zeros(3), 0.1)
    assert again.libraries() == [library] and library.read_bytes() == original
    expected = PlantIntegrator(plant).advance(x, thrust, thrust, np.zeros(3), 0.1)
    np.testing.assert_allclose(stepped, expected, rtol=1e-12, atol=1e-12)
