"""The single-precision export (issue 34: casadi_real float, DAQP_SINGLE_PRECISION, for
Cortex-M4F-class parts) against the double export on the paper scenario's recorded flight
(the benchmark's recording, both phases), each built for this machine by its own Makefile;
and, where the cross toolchain and QEMU are installed, the single-precision firmware on
the Cortex-M4F board (mps2-an386) against the host's single-precision build, exactly.

The tolerance is float's epsilon times the condition of the problem. A float build computes
the step of inputs rounded to float (relative error <= eps/2 each, eps = 2^-23) with every
intermediate rounded likewise; for a backward-stable computation (sums, Cholesky, triangular
solves, DAQP's LDL' updates) the internal roundings act as perturbations of the same
relative size, so the forward error is bounded by eps times the problem's condition number
with respect to relative perturbations of its data. That condition is estimated per record
with the double build itself (statistical condition estimation, Kenney and Laub 1994): the
step run on its inputs each multiplied by (1 + eps r), r uniform in [-1, 1], in `SAMPLES`
draws; the largest change of the moves du is eps x the condition in the max norm (to a
factor of sqrt(n) for the worst alignment of n roundings). The tolerance is
2 sqrt(n_in) x that change (n_in: the step's input values; 2: the input roundings and the
internal ones), plus a floor of 1e-6 N for a record whose moves do not change at all under
the perturbation. A wrong type at one boundary (a double read as float bits) gives errors of
order 1 and a wrong active set errors of the order of the move itself: both fail.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.bench import recorded_inputs
from uuv_casadi.codegen.budget import TargetBudget
from uuv_casadi.codegen.compiler import compiler_available
from uuv_casadi.codegen.example import example_outputs, make
from uuv_casadi.codegen.export import export_solvers, write_example_input
from uuv_casadi.codegen.firmware import (
    Board,
    Precision,
    build_firmware,
    firmware_phase,
    missing_tools,
    run_firmware,
    spread,
    write_firmware,
)
from uuv_casadi.codegen.generate import step_work_sizes
from uuv_casadi.config import FieldError
from uuv_casadi.formulation.signature import STEP_INPUTS, STEP_OUTPUTS

EPS_FLOAT = float(np.finfo(np.float32).eps)
#: Records compared per phase, spread over the recording (first and last included): the
#: step runs them in order, warm-started from the one before as in a mission.
RECORDS = 40
#: Draws of the condition estimate (module docstring).
SAMPLES = 3
#: The floor of the tolerance [N, N m].
FLOOR = 1e-6


def _perturbed(records, rng):
    """`records` with every input value multiplied by (1 + eps r), r uniform in [-1, 1]."""
    out = []
    for record in records:
        values = {}
        for name in STEP_INPUTS:
            v = np.asarray(getattr(record, name), dtype=float)
            values[name] = v * (1 + EPS_FLOAT * rng.uniform(-1, 1, v.shape))
        out.append(dataclasses.replace(record, **values))
    return out


def _run(folder: Path, symbol: str, records, path: Path) -> list[np.ndarray]:
    """The example program of the phase in `folder` on `records` (written to `path`)."""
    write_example_input(path.parent, records, path.name)
    return example_outputs(folder / f"{symbol}_example", path)


@pytest.fixture(scope="module")
def builds(scenario, qp_solvers, paper_export, tmp_path_factory):
    """The double export (`paper_export`: docs/codegen.md's, each phase built for this
    machine) and the single one (exported and built here), run on the same records (the
    double one also on `SAMPLES` perturbed copies): the records per phase, the outputs per
    phase and precision (Precision.DOUBLE: the unperturbed run, then the samples), the
    export folders."""
    if not compiler_available() or shutil.which("make") is None:
        pytest.skip("no C compiler ($CC or cc) or make on PATH: the exports cannot be built")
    recorded = recorded_inputs(scenario, qp_solvers)
    records = {phase: spread(steps, RECORDS) for phase, steps in recorded.items()}
    rng = np.random.default_rng(34)
    scratch = tmp_path_factory.mktemp("records")
    single = tmp_path_factory.mktemp("single")
    keys = {phase: "single" for phase in qp_solvers}
    export_solvers(qp_solvers, single, str(scenario.path), keys, precision=Precision.SINGLE)
    folders = {Precision.DOUBLE: paper_export, Precision.SINGLE: single}
    results: dict = {}
    for phase, solver in qp_solvers.items():
        make(single / phase.value, "example")
        for precision, out in folders.items():
            folder = out / phase.value
            tag = f"{phase.value}-{precision.value}"
            runs = [_run(folder, solver.symbol, records[phase], scratch / f"{tag}.txt")]
            if precision is Precision.DOUBLE:
                runs += [
                    _run(
                        folder,
                        solver.symbol,
                        _perturbed(records[phase], rng),
                        scratch / f"{tag}{k}.txt",
                    )
                    for k in range(SAMPLES)
                ]
            results.setdefault(phase, {})[precision] = runs
    return records, results, folders


def _moves(solver, outputs: np.ndarray) -> np.ndarray:
    """The du entries of one record's flat outputs (signature order: du first)."""
    return outputs[: solver.function.nnz_out(STEP_OUTPUTS.index("du"))]


def test_single_precision_moves_within_float_eps_times_condition(builds, qp_solvers):
    records, results, _ = builds
    ratios = []
    for phase, solver in qp_solvers.items():
        (double, *samples), (single,) = (results[phase][p] for p in Precision)
        assert len(double) == len(single) == len(records[phase])
        n_in = sum(solver.function.nnz_in(i) for i in range(solver.function.n_in()))
        for k, (a, b) in enumerate(zip(double, single, strict=True)):
            assert np.all(np.isfinite(b)), f"{phase.value} record {k}: non-finite single output"
            du_d, du_s = _moves(solver, a), _moves(solver, b)
            change = max(float(np.max(np.abs(_moves(solver, s[k]) - du_d))) for s in samples)
            tolerance = 2 * np.sqrt(n_in) * change + FLOOR
            error = float(np.max(np.abs(du_s - du_d)))
            ratios.append(error / tolerance)
            assert error <= tolerance, (
                f"{phase.value} record {k}: |du_single - du_double| = {error:.3g} N > "
                f"2 sqrt({n_in}) x {change:.3g} + {FLOOR:g} = {tolerance:.3g} (the double "
                f"step's change under relative input perturbations of eps_float)"
            )
    assert max(ratios) > 0  # not vacuous: the single build differs somewhere (it is float)


def test_single_precision_export_is_float_throughout(builds, qp_solvers):
    """The single export's step header, CasADi's parts and its Makefile say float (and
    DAQP's single precision); the double export's say double and define nothing."""
    folders = builds[2]
    for precision, real in ((Precision.SINGLE, "float"), (Precision.DOUBLE, "double")):
        for phase, solver in qp_solvers.items():
            folder = folders[precision] / phase.value
            for name in (f"{solver.symbol}.h", f"{solver.symbol}_parts.c"):
                assert f"#define casadi_real {real}\n" in (folder / name).read_text()
            defines = "-DDAQP_SINGLE_PRECISION" in (folder / "Makefile").read_text()
            assert defines == (precision is Precision.SINGLE)


@pytest.mark.slow
def test_cortex_m4f_firmware_equals_the_host_single_build(builds, qp_solvers):
    """The single export's test firmware on QEMU's mps2-an386 (Cortex-M4F, FPv4-SP) gives
    the host's single-precision outputs bit for bit (both IEEE single, no contraction under
    -std=c99) on records spread over the recording."""
    missing = missing_tools() + ([] if shutil.which("make") else ["make"])
    if missing:
        pytest.skip(f"{', '.join(missing)} not on PATH: the Cortex-M4F firmware is not built")
    records, _, folders = builds
    out = folders[Precision.SINGLE]
    phases = []
    for phase, solver in qp_solvers.items():
        sizes = step_work_sizes(solver)
        phases.append(firmware_phase(solver, sizes, spread(records[phase], 4)))
    folder = write_firmware(out, phases, Board.MPS2_AN386, Precision.SINGLE)
    build_firmware(folder)
    board = run_firmware(folder, board=Board.MPS2_AN386)
    for phase, solver in qp_solvers.items():
        path = out / f"fw-{phase.value}.txt"
        host = _run(out / phase.value, solver.symbol, spread(records[phase], 4), path)
        assert board.statuses[phase.value] == [0] * len(host)
        for k, (a, b) in enumerate(zip(board.outputs[phase.value], host, strict=True)):
            assert np.array_equal(a, b), f"{phase.value} record {k}: board != host"


def test_the_target_names_a_precision_and_a_board_checked_at_load():
    """Old files keep the default (double on the Cortex-M7); a double target on the
    Cortex-M4F board is refused (its FPU has no double precision), single on it accepted."""
    assert TargetBudget().precision is Precision.DOUBLE
    assert TargetBudget().board is Board.MPS2_AN500
    m4f = {"name": "cortex-m4f", "clock_hz": 168e6, "board": Board.MPS2_AN386}
    single = TargetBudget(precision=Precision.SINGLE, **m4f)
    assert single.board.spec.machine == "mps2-an386" and not single.board.spec.double_fpu
    with pytest.raises(FieldError, match="expected single on mps2-an386"):
        TargetBudget(**m4f)
    # the Cortex-M7's default clock or name on the M4F board: a budget silently 2.9x optimistic
    with pytest.raises(FieldError, match=r"clock on mps2-an386 \(the default"):
        TargetBudget(precision=Precision.SINGLE, name="cortex-m4f", board=Board.MPS2_AN386)
    with pytest.raises(FieldError, match=r"name on mps2-an386 \(the default"):
        TargetBudget(precision=Precision.SINGLE, clock_hz=168e6, board=Board.MPS2_AN386)
