"""The compact C step (#22): loops over per-step kernels, DAQP warm-started from the last
working set. Warm and cold solutions agree, the warm start resets where it must, and the
Cortex-M7 build fits the issue's budget."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess

import numpy as np
import pytest

from uuv_casadi.codegen.abi import WarmStart
from uuv_casadi.codegen.compiled import compiled_solver
from uuv_casadi.codegen.example import make
from uuv_casadi.codegen.export import export_solvers, write_example_input
from uuv_casadi.codegen.package import step_memory
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import STEP_OUTPUTS
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE
from uuv_casadi.simulation.tracking import tracking_run

from .conftest import PAPER

pytestmark = pytest.mark.slow

#: The issue's budget per phase: Cortex-M7 text and work arrays [B].
BUDGET_BYTES = 64 * 1024


@pytest.fixture(scope="module")
def record(scenario, qp_solvers):
    return tracking_run(scenario, qp_solvers, duration_s=12.0, switch_time_s=6.0)


@pytest.fixture(scope="module")
def compiled(qp_solvers, build_cache):
    return {p: compiled_solver(s, root=build_cache) for p, s in qp_solvers.items()}


@pytest.mark.parametrize("phase", list(Phase))
def test_warm_and_cold_solutions_agree(compiled, record, phase):
    """Consecutive recorded steps: started from the last working set, DAQP reaches the
    same solution as from scratch (to 1e-9: the solver's tolerances are 1e-12-ish), in no
    more iterations in the median."""
    caller = compiled[phase].caller
    steps = record.phase_inputs(phase)
    assert len(steps) >= 20
    warm, cold, starts = [], [], []
    caller.reset()
    for step in steps:
        out = caller(step)
        warm.append((out, caller.iterations))
        starts.append(caller.buffered.start)
    for step in steps:
        caller.reset()
        out = caller(step)
        assert caller.buffered.start is WarmStart.COLD
        cold.append((out, caller.iterations))
    assert starts[0] is WarmStart.COLD
    assert starts[1:].count(WarmStart.WARM) >= 0.9 * (len(steps) - 1), starts
    for (w, _), (c, _) in zip(warm, cold, strict=True):
        for name in STEP_OUTPUTS:
            np.testing.assert_allclose(getattr(w, name), getattr(c, name), rtol=0, atol=1e-9)
    warm_iterations = [n for _, n in warm[1:]]
    cold_iterations = [n for _, n in cold[1:]]
    assert min(cold_iterations) >= 1
    assert np.median(warm_iterations) <= np.median(cold_iterations)


def test_a_refused_step_and_reset_clear_the_warm_start(compiled, record):
    """A call the step refuses (an input beyond the input rule) leaves no working set to
    start from: the next QP starts cold, as after `reset`."""
    caller = compiled[Phase.LONG].caller
    steps = record.phase_inputs(Phase.LONG)
    caller.reset()
    caller(steps[0])
    assert caller.buffered.start is WarmStart.COLD
    caller(steps[1])
    assert caller.buffered.start is WarmStart.WARM
    bad = dataclasses.replace(steps[2], du_guess=np.full_like(steps[2].du_guess, 1e150))
    with pytest.raises(RuntimeError, match="status 2"):
        caller(bad)
    caller(steps[3])
    assert caller.buffered.start is WarmStart.COLD
    caller(steps[4])
    assert caller.buffered.start is WarmStart.WARM
    caller.reset()
    caller(steps[5])
    assert caller.buffered.start is WarmStart.COLD


def test_example_program_reports_warm_and_cold_iterations(qp_solvers, record, tmp_path):
    """The exported example program warm-starts along a recording and, with -c, starts
    every call cold; both print the iterations, and their outputs agree to 1e-9."""
    solver = qp_solvers[Phase.SHORT]
    keys = {Phase.SHORT: "test"}
    folder = export_solvers({Phase.SHORT: solver}, tmp_path, str(PAPER), keys)[Phase.SHORT].folder
    records = write_example_input(folder, record.phase_inputs(Phase.SHORT), "records.txt")
    make(folder)
    program = str(folder / f"{solver.symbol}_example")
    runs = {}
    for mode in ([], ["-c"]):
        out = subprocess.run(
            [program, "-p", *mode, str(records)], capture_output=True, text=True, check=True
        ).stdout
        lines = [line for line in out.splitlines() if line.startswith("out:")]
        values = np.array([[float.fromhex(v) for v in line.split()[1:]] for line in lines])
        stats = dict(kv.split("=") for kv in out.split("iterations:")[1].splitlines()[0].split())
        runs["cold" if mode else "warm"] = (values, stats)
    (warm, w), (cold, c) = runs["warm"], runs["cold"]
    n = len(record.phase_inputs(Phase.SHORT))
    assert int(c["cold"]) == n and int(c["warm"]) == 0
    assert int(w["cold"]) == 1 and int(w["warm"]) + int(w["fallback"]) == n - 1
    assert float(w["median"]) <= float(c["median"])
    np.testing.assert_allclose(warm, cold, rtol=0, atol=1e-9)


@pytest.mark.skipif(
    shutil.which("arm-none-eabi-gcc") is None, reason="arm-none-eabi-gcc is not installed"
)
def test_cortex_m7_step_fits_the_budget(qp_solvers, tmp_path):
    """Each phase's step (its glue and CasADi's kernels, DAQP shared and apart) compiles for
    the Cortex-M7 at -O2 into at most 64 KiB of text and no data or bss, and its work arrays
    take at most 64 KiB on a 32-bit CPU."""
    keys = {phase: "test" for phase in qp_solvers}
    exported = export_solvers(qp_solvers, tmp_path, str(PAPER), keys)
    for phase, e in exported.items():
        memory = step_memory(e)
        step = memory["cortex_m7"]["step"]
        assert step["text"] <= BUDGET_BYTES and step["data"] == 0 and step["bss"] == 0, (
            phase,
            step,
        )
        assert memory["work_bytes"] <= BUDGET_BYTES, (phase, memory["work_bytes"])


def _limited_run(solver, records, folder, warm: int, cold: int):
    """The example built with its iteration limits lowered, run on `records`: every
    record's outputs (rows) and the iterations line's counts."""
    flags = f"-std=c99 -O2 -Wall -Wextra -Werror -DWARM_ITER_LIMIT={warm} -DCOLD_ITER_LIMIT={cold}"
    subprocess.run(["make", "-C", str(folder), "clean"], capture_output=True, check=True)
    make(folder, env={"CFLAGS": flags})
    program = str(folder / f"{solver.symbol}_example")
    out = subprocess.run([program, "-p", str(records)], capture_output=True, text=True, check=True)
    lines = [line for line in out.stdout.splitlines() if line.startswith("out:")]
    values = np.array([[float.fromhex(v) for v in line.split()[1:]] for line in lines])
    stats = dict(kv.split("=") for kv in out.stdout.split("iterations:")[1].splitlines()[0].split())
    return values, {k: int(v) for k, v in stats.items()}


def test_a_step_at_its_iteration_limits_stops_there_and_says_so(qp_solvers, record, tmp_path):
    """With no warm iteration allowed (-DWARM_ITER_LIMIT=0), every warm start falls back
    to a cold solve and reaches the unlimited step's answer; with the cold solve cut short
    too (-DCOLD_ITER_LIMIT=3: the short phase's cold solves take 5), no step runs more than
    3 iterations and each returns DAQP's last iterate: finite, not the solution, and
    judged by its constraint residual as any answer is (the command rule applies a plan
    within the tolerance, feasible though not optimal, and falls back on any other)."""
    solver = qp_solvers[Phase.SHORT]
    keys = {Phase.SHORT: "limits"}
    folder = export_solvers({Phase.SHORT: solver}, tmp_path, str(PAPER), keys)[Phase.SHORT].folder
    steps = record.phase_inputs(Phase.SHORT)
    records = write_example_input(folder, steps, "records.txt")
    fn = solver.function
    ends = np.cumsum([fn.nnz_out(i) for i in range(fn.n_out())])
    residual = ends[fn.name_out().index("residual")] - 1
    free, _ = _limited_run(solver, records, folder, warm=100, cold=1000)
    fallen, stats = _limited_run(solver, records, folder, warm=0, cold=1000)
    assert stats["fallback"] == len(steps) - 1 and stats["warm"] == 0, stats
    np.testing.assert_allclose(fallen, free, rtol=0, atol=1e-9)
    cut, stats = _limited_run(solver, records, folder, warm=0, cold=3)
    assert stats["max"] <= 3 and stats["cold"] == len(steps), stats
    assert np.isfinite(cut).all() and (free[:, residual] <= RESIDUAL_TOLERANCE).all()
    k = fn.name_out().index("du")
    du = slice(ends[k] - fn.nnz_out(k), ends[k])
    moved = np.abs(cut[:, du] - free[:, du]).max(axis=1)
    assert (moved > 1e-6).all(), moved  # the limit binds on every step
    # the iterate is judged as any answer: here some are feasible, some not
    assert 0 < (cut[:, residual] <= RESIDUAL_TOLERANCE).sum() < len(steps), cut[:, residual]
