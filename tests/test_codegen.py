"""Generated C: compiled == in-process to 1e-9, the export builds warning-free and runs
valgrind-clean, and toolchain problems give one clear line."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.bench import backend_name
from uuv_casadi.codegen.compiled import compiled_solver
from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.codegen.entries import MANIFEST
from uuv_casadi.codegen.example import make, run_example
from uuv_casadi.codegen.export import (
    EXAMPLE_STEPS,
    example_inputs,
    export_phase,
    write_example_input,
)
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import STEP_OUTPUTS, call_step
from uuv_casadi.formulation.solvers import Execution, build_phase_solvers
from uuv_casadi.simulation.tracking import tracking_run

from .conftest import PAPER, scenario_variant, tiny_mpc

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def solvers(qp_solvers):
    return qp_solvers


@pytest.fixture(scope="module")
def record(scenario, solvers):
    return tracking_run(scenario, solvers, duration_s=12.0, switch_time_s=6.0)


@pytest.fixture(scope="module")
def build_dir(build_cache):
    """The session's build cache: the paper's phases are compiled once for every module."""
    return build_cache


@pytest.fixture(scope="module")
def compiled(scenario, solvers, build_dir):
    return {p: compiled_solver(s, root=build_dir) for p, s in solvers.items()}


@pytest.mark.parametrize("phase", list(Phase))
def test_compiled_equals_in_process(solvers, compiled, record, phase):
    steps = record.phase_inputs(phase)
    for step in steps[:: max(1, len(steps) // 8)] + example_inputs(solvers[phase], 3):
        ours = call_step(solvers[phase].function, step)
        theirs = call_step(compiled[phase].function, step)
        compiled[phase].caller.reset()  # cold, as casadi.external's fresh work arrays
        fast = compiled[phase].caller(step)  # the controller's buffered call
        for name in STEP_OUTPUTS:
            np.testing.assert_allclose(
                getattr(theirs, name), getattr(ours, name), rtol=1e-9, atol=1e-9
            )
            np.testing.assert_array_equal(getattr(fast, name), getattr(theirs, name))


def test_cache_is_reused(scenario, solvers, compiled, build_dir):
    """One folder per phase, no staging folder left behind; compiling again loads the same
    library and adds nothing (the cache is shared with the session: other entries are in it)."""
    root = build_dir.resolve()
    folders = {c.library.parent for c in compiled.values()}
    assert len(folders) == 2 and all(f.parent == root and (f / MANIFEST).is_file() for f in folders)
    before = sorted(p for p in root.iterdir() if p.is_dir())
    assert not [p for p in before if p.name.startswith(".")]  # staging folders are removed
    again = compiled_solver(solvers[Phase.LONG], root=build_dir)
    assert sorted(p for p in root.iterdir() if p.is_dir()) == before
    assert again.library == compiled[Phase.LONG].library
    assert again.execution is Execution.C and backend_name(again) == "c"


def _truncate_and_rehash(folder):
    library = next(folder.glob("*.so"))
    data = library.read_bytes()
    library.unlink()  # a new inode: a loaded copy stays mapped
    library.write_bytes(data[: len(data) // 2])
    manifest = json.loads((folder / MANIFEST).read_text())
    manifest["files"][library.name] = hashlib.sha256(library.read_bytes()).hexdigest()
    (folder / MANIFEST).write_text(json.dumps(manifest))


CORRUPTIONS = {
    "library edited": lambda f: _replace_bytes(next(f.glob("*.so")), b"\0"),
    "library truncated, manifest rehashed": _truncate_and_rehash,
    "manifest deleted": lambda f: (f / MANIFEST).unlink(),
    "manifest is a list": lambda f: (f / MANIFEST).write_text("[1, 2]"),
    "manifest is not JSON": lambda f: (f / MANIFEST).write_text("{"),
    "folder is a file": lambda f: (shutil.rmtree(f), f.write_text("x")),
}


def _replace_bytes(library, extra):
    data = library.read_bytes()
    library.unlink()
    library.write_bytes(data + extra)


@pytest.fixture(scope="module")
def tiny(scenario, tmp_path_factory):
    """A 5-step short phase (compiles in about a second) and a built cache entry of it."""
    short = scenario.mpc.phases[Phase.SHORT]
    spec = dataclasses.replace(short, horizon=5, moves=2, constraint_stride=1)
    mpc = dataclasses.replace(scenario.mpc, phases={Phase.SHORT: spec})
    solver = build_phase_solvers(scenario.vehicle, mpc)[Phase.SHORT]
    root = tmp_path_factory.mktemp("tiny")
    compiled_solver(solver, root=root)
    return solver, root


@pytest.mark.parametrize("corruption", list(CORRUPTIONS))
def test_a_corrupt_cache_entry_is_rebuilt(tiny, tmp_path, corruption):
    """Every corruption ends in a rebuild whose answers equal the in-process solver's."""
    solver, built = tiny
    root = tmp_path / "cache"
    shutil.copytree(built, root)
    folder = next(p for p in root.iterdir() if p.name.startswith(solver.symbol))
    CORRUPTIONS[corruption](folder)
    rebuilt = compiled_solver(solver, root=root)
    assert (folder / MANIFEST).is_file() and folder.is_dir()
    step = example_inputs(solver, 1)[0]
    ours, theirs = call_step(solver.function, step), call_step(rebuilt.function, step)
    np.testing.assert_allclose(theirs.du, ours.du, rtol=1e-9, atol=1e-9)


def test_unwritable_build_root_is_one_clear_line(tiny):
    with pytest.raises(CodegenError, match=r"cannot create the solver cache in /proc/uuv"):
        compiled_solver(tiny[0], root=Path("/proc/uuv/solvers"))


def test_missing_compiler_is_one_clear_line(scenario, solvers, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-cc-anywhere")
    with pytest.raises(
        CodegenError, match=r"no C compiler: 'no-such-cc-anywhere' from the CC variable"
    ):
        compiled_solver(solvers[Phase.LONG], root=tmp_path)


def test_failed_compile_names_the_log(scenario, solvers, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")
    with pytest.raises(CodegenError, match=r"failed \(exit 1\); see .*\.build\.log") as info:
        compiled_solver(solvers[Phase.LONG], root=tmp_path)
    log = str(info.value).rsplit("see ", 1)[1]
    assert (tmp_path / log.rsplit("/", 1)[1]).is_file()


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
def test_export_builds_warning_free_and_runs(solvers, record, paper_export, tmp_path):
    """The short phase's export as `export_phase` writes it (its sources are those of the
    paper export docs/codegen.md builds, `paper_export`: a copy of that build, the times
    kept, is what make finds up to date and what runs)."""
    solver = solvers[Phase.SHORT]
    written = export_phase(solver, tmp_path / "written", str(PAPER), "test")
    for name in ("short", "daqp"):
        shutil.copytree(paper_export / name, tmp_path / name)
    for path in sorted(written.folder.iterdir()):
        if path.name != "README.md":  # names the config and the key
            assert (tmp_path / "short" / path.name).read_bytes() == path.read_bytes(), path
    exported = dataclasses.replace(written, folder=tmp_path / "short")
    steps = record.phase_inputs(Phase.SHORT)[:5]
    write_example_input(exported.folder, steps)
    make(exported.folder)  # -std=c99 -O3 -Wall -Wextra -Werror
    for name in ("libuuv_short_step.a", "libuuv_short_step.so", "uuv_short_step_example"):
        assert (exported.folder / name).is_file()
    ldd = subprocess.run(
        ["ldd", str(exported.folder / "libuuv_short_step.so")], capture_output=True, text=True
    )
    deps = {line.split()[0] for line in ldd.stdout.splitlines() if "=>" in line}
    assert deps <= {"libm.so.6", "libc.so.6"}, deps
    timing = run_example(exported.folder, solver.symbol, exported.folder / "example_input.txt")
    assert timing.records == 5
    out = subprocess.run(
        [str(exported.folder / "uuv_short_step_example"), "example_input.txt"],
        cwd=exported.folder,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    du0 = np.array(out.split("du0:")[1].split("\n")[0].split(), dtype=float)
    expected = call_step(solver.function, steps[-1]).du[:, 0]
    np.testing.assert_allclose(du0, expected, rtol=1e-7, atol=1e-9)
    readme = (exported.folder / "README.md").read_text()
    assert "sz_w" in readme and "without malloc" in readme
    if shutil.which("valgrind"):
        proc = subprocess.run(
            ["valgrind", "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=all",
             "./uuv_short_step_example", "example_input.txt"],
            cwd=exported.folder, capture_output=True, text=True, check=False,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert "ERROR SUMMARY: 0 errors" in proc.stderr


def test_cli_codegen_and_bench_json(build_cache, tmp_path):
    """`codegen` then `bench --json` on the paper scenario with 5-step phases (`tiny_mpc`:
    the files and the document's keys are the point, not the paper's figures), in the
    session's build cache ($UUV_CASADI_BUILD_DIR: DAQP's sdist is fetched once)."""
    records = set(build_cache.glob("record-*"))
    config = scenario_variant(tmp_path, tiny_mpc)
    out = tmp_path / "export"
    subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "codegen", str(config), "--out", str(out)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    assert (out / "long" / "Makefile").is_file() and (out / "short" / "main.c").is_file()
    example = (out / "short" / "example_input.txt").read_text().splitlines()
    assert len(example) == EXAMPLE_STEPS
    assert set(build_cache.glob("record-*")) == records  # no closed-loop run was needed
    doc_path = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "bench", str(config), "--steps", "10",
         "--json", str(doc_path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(doc_path.read_text())
    assert set(doc) == {"machine", "results", "pure_c", "budget"}
    assert [r["phase"] for r in doc["budget"]] == ["long", "short"]  # `codegen.budget`
    assert all(r["line"].startswith(f"budget {r['phase']}: ") for r in doc["budget"])
    keys = {
        "phase",
        "backend",
        "median_ms",
        "p90_ms",
        "p99_ms",
        "max_ms",
        "mean_iterations",
        "steps",
    }
    assert {(r["phase"], r["backend"]) for r in doc["results"]} == {
        (p, b) for p in ("long", "short") for b in ("c", "casadi", "ipopt")
    }
    assert all(keys <= set(r) for r in doc["results"])
    compiled = [r for r in doc["results"] if r["backend"] == "c"]
    assert all(r["median_iterations"] >= 1 and r["max_iterations"] >= 1 for r in compiled)
    assert {r["phase"] for r in doc["pure_c"]} == {"long", "short"}
    for row in doc["pure_c"]:  # DAQP's iterations, warm along the recording and cold
        warm, cold = row["iterations"]["warm"], row["iterations"]["cold"]
        assert warm["cold"] == 1 and warm["warm"] + warm["fallback"] == row["steps"] - 1
        assert cold["cold"] == row["steps"] and cold["median"] >= warm["median"] >= 1
        assert row["cold_median_ms"] > 0


def test_cli_codegen_bad_config_is_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(PAPER.read_text().replace("dt: 0.25", "dt: -0.25"))
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "codegen", str(bad), "--out", str(tmp_path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "mpc.phases.long.dt" in proc.stderr
