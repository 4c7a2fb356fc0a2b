"""`uuv-casadi codegen`: one self-contained C folder per phase, for embedded targets.

Each ``OUT/<phase>/`` holds the generated step function (``.c``/``.h``), a Makefile (static
and shared library plus a timed example), ``main.c``, an example input and a README with
the signature and work-array sizes, all rendered from ``codegen/templates``
(`generate.render`; package data, found wherever uuv_casadi is installed).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

import uuv_casadi
from uuv_casadi.codegen.abi import STEP_IW
from uuv_casadi.codegen.daqp_source import DAQP_VERSION, copy_daqp, daqp_source
from uuv_casadi.codegen.firmware import Precision
from uuv_casadi.codegen.generate import (
    WorkSizes,
    render,
    step_work_sizes,
    uses_daqp_glue,
    work_size_values,
    write_step_sources,
)
from uuv_casadi.codegen.generate import templates_dir as templates_dir
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import (
    INPUT_LIMIT,
    INPUT_MEANING,
    OUTPUT_MEANING,
    STATUS_MEANING,
    STEP_INPUTS,
    STEP_OUTPUTS,
    StepInputs,
)
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE, PhaseSolver

#: Records in the export's example input.
EXAMPLE_STEPS = 20


@dataclass(frozen=True)
class ExportedPhase:
    phase: Phase
    folder: Path
    sizes: WorkSizes


def _shape(sp: ca.Sparsity) -> str:
    return f"{sp.size1()} x {sp.size2()}"


def export_phase(
    solver: PhaseSolver,
    folder: Path,
    config: str,
    key: str,
    precision: Precision = Precision.DOUBLE,
) -> ExportedPhase:
    """Write one phase's export folder (a DAQP phase builds with ``../daqp``: `export_daqp`)
    in `precision` (its casadi_real)."""
    fn = solver.function
    sources = write_step_sources(solver, folder, precision.c_type)
    sizes = step_work_sizes(solver)
    real, integer, pointer = precision.real_bytes, 8, 8  # the README's table: a 64-bit host [B]
    spec = solver.spec
    # The Makefile's solver variables: a DAQP phase builds DAQP's sources (../daqp) into a
    # static library with the same compiler and flags; a qrqp phase links nothing.
    if uses_daqp_glue(solver):
        solver_vars = render("Makefile_daqp.in", {})
        needs_note = " (DAQP's sources in ../daqp, compiled with the same CC and CFLAGS)"
        build_note = (
            f"The QP solver is DAQP {DAQP_VERSION}, compiled from its C sources in `../daqp` "
            "(MIT licence, copied unmodified from the PyPI sdist) into `libdaqp.a` with the "
            "same `CC` and `CFLAGS`: nothing outside this export is needed. "
            "**For another CPU**: `make CC=<cross-cc> CFLAGS='<flags>'` "
            "(e.g. `make example CC=aarch64-linux-gnu-gcc LDFLAGS=-static`: a static build "
            "is the example program only, as a shared library cannot link `-static`). Link "
            "`libdaqp.a` next to the static library in your firmware; `../firmware` is a "
            "bare-metal example."
        )
    else:
        solver_vars = render("Makefile_qrqp.in", {})
        needs_note = " (the qrqp solver is generated C: nothing else to link)"
        build_note = (
            "The QP solver is CasADi's qrqp, generated into the C file: nothing to link "
            "but libm. For another CPU: `make CC=<cross-cc>`."
        )
    in_nnz = [fn.sparsity_in(i).nnz() for i in range(fn.n_in())]
    out_nnz = [fn.sparsity_out(i).nnz() for i in range(fn.n_out())]
    values = {
        "symbol": solver.symbol,
        "sources": " ".join(p.name for p in sources),
        "phase": solver.phase.value,
        "needs_note": needs_note,
        "solver_vars": solver_vars,
        "defines": precision.defines,
        **work_size_values(sizes),
        "sz_iw_alloc": sizes.allocated().iw,
        "sz_arg_bytes": sizes.arg * pointer,
        "sz_res_bytes": sizes.res * pointer,
        "sz_iw_bytes": sizes.iw * integer,
        "sz_w_bytes": sizes.w * real,
        "n_in_values": sum(in_nnz),
        "n_out_values": sum(out_nnz),
        "n_inputs": solver.problem.control.n_inputs,
        "config": config,
        "version": uuv_casadi.__version__,
        "casadi_version": ca.__version__,
        "dt": spec.dt,
        "hold": spec.hold.value.upper(),
        "discretisation": spec.discretisation.value,
        "horizon": spec.horizon,
        "moves": spec.moves,
        "solver": spec.solver.value,
        "hash": key,
        "build_note": build_note,
        "inputs_table": "\n".join(
            f"| {i} | `{n}` | {_shape(fn.sparsity_in(i))} | {INPUT_MEANING[n]} |"
            for i, n in enumerate(STEP_INPUTS)
        ),
        "outputs_table": "\n".join(
            f"| {i} | `{n}` | {_shape(fn.sparsity_out(i))} | {OUTPUT_MEANING[n]} |"
            for i, n in enumerate(STEP_OUTPUTS)
        ),
        "status_table": "\n".join(
            f"| {status.value} | `UUV_STEP_{status.name}` | {meaning} |"
            for status, meaning in STATUS_MEANING.items()
        ),
        "input_limit": f"{INPUT_LIMIT:g}",
        "residual_tolerance": f"{RESIDUAL_TOLERANCE:g}",
        "warm_start": int(uses_daqp_glue(solver)),
        "warm_start_section": _warm_start_section(solver),
    }
    for template, target in (
        ("Makefile.in", "Makefile"),
        ("main.c.in", "main.c"),
        ("README.md.in", "README.md"),
    ):
        (folder / target).write_text(render(template, values))
    return ExportedPhase(solver.phase, folder, sizes)


def _warm_start_section(solver: PhaseSolver) -> str:
    """The phase README's "Warm start" section (`abi.STEP_IW`): DAQP phases only."""
    if not uses_daqp_glue(solver):
        return ""
    words = ", ".join(f"`iw[UUV_STEP_IW_{name.upper()}]`" for name in STEP_IW.names)
    return (
        "## Warm start\n\n"
        f"The step keeps DAQP's working set in `iw` ({words}: the first entries) and starts "
        "the next QP from it, at most `WARM_ITER_LIMIT` (2 n_z) iterations before it solves "
        "cold instead, in at most `COLD_ITER_LIMIT` (1000; define either lower to bound a "
        "step's time); the warm and the cold solution agree to the solver's tolerance. Keep "
        "`iw` between the steps of this phase, and set `iw[UUV_STEP_IW_WARM] = 0` to start "
        "cold: on a phase swap, after a step whose answer you did not apply, and before the "
        "first step if `iw` is not zeroed (anything but this phase's own tag there starts "
        "cold, and a stale tag only costs iterations). After a call, "
        "`iw[UUV_STEP_IW_ITERATIONS]` holds DAQP's iterations and `iw[UUV_STEP_IW_START]` how "
        "the QP started (`UUV_STEP_START_*`: skipped, cold, warm, or warm then cold). A call "
        "the step refuses leaves `iw` as it was. `main.c -c` runs every call cold.\n\n"
        "## Re-allocation\n\n"
        "The thrust rows use the allocation held at the start of `w` (`W_PINV`, "
        "`W_THRUST_LOWER`, `W_THRUST_UPPER`): the step writes its nominal one there before "
        "its first solve, unless `iw[UUV_STEP_IW_ALLOCATION]` marks one already there. "
        f"`{solver.symbol}_allocate(iw, w, pinv, lower, upper)` puts another there (a "
        "failed thruster: its row of pinv zero): from the next call on, every planned "
        "thrust pinv u is held within [lower, upper] N (pinv column-major, thrusters x "
        "inputs). Keep `w` between calls as you keep `iw`.\n"
    )


def export_daqp(out: Path, source: Path | None = None) -> Path:
    """Copy DAQP's verified sources into ``out/daqp`` (shared by the phase folders)."""
    folder = out / "daqp"
    copy_daqp(folder, daqp_source(source))
    return folder


def export_solvers(
    solvers: dict[Phase, PhaseSolver],
    out: Path,
    config: str,
    keys: dict[Phase, str],
    daqp: Path | None = None,
    precision: Precision = Precision.DOUBLE,
) -> dict[Phase, ExportedPhase]:
    """Write ``out/<phase>/`` for every solver and, if any phase uses DAQP, ``out/daqp``
    (from `daqp`: see `daqp_source`), in `precision`."""
    if any(uses_daqp_glue(s) for s in solvers.values()):
        export_daqp(out, daqp)
    return {
        phase: export_phase(solver, out / phase.value, config, keys[phase], precision)
        for phase, solver in solvers.items()
    }


def example_inputs(solver: PhaseSolver, count: int = EXAMPLE_STEPS) -> list[StepInputs]:
    """A short deterministic set of step inputs, no simulation needed: the UUV at rest at
    6 m depth, heading 0, asked to reach a target 0.5-4 m ahead, abeam and below it, with
    a heading change of up to 0.2 rad, the deck 6 m below the target, in a 0.5 kn current
    (NED [0.18, 0.18, 0] m/s)."""
    problem, spec = solver.problem, solver.spec
    layout, pose = problem.layout, problem.control.outputs
    horizon, moves, n_in = spec.horizon, spec.moves, problem.control.n_inputs
    records = []
    for k in range(count):
        share = (k + 1) / count
        x = np.zeros(layout.size)
        x[layout.position] = (0.0, 0.0, 6.0)
        target = np.zeros(pose.size)
        target[pose.position] = (4.0 * share, 2.0 * share - 1.0, 6.0 + 1.5 * share)
        target[pose["psi"]] = 0.2 * share
        records.append(
            StepInputs(
                x=x,
                x_prev=x,
                u_start=np.zeros(n_in),
                u_end=np.zeros(n_in),
                ref=np.tile(target[:, None], (1, horizon)),
                depth_limit=np.full((1, horizon), target[pose["z"]] + 6.0),
                psi_ms=float(target[pose["psi"]]),
                du_guess=np.zeros((n_in, moves)),
                d_prev=np.zeros(layout.size),
                d_gain=1.0,
                current=np.array([0.18, 0.18, 0.0]),
            )
        )
    return records


def write_example_input(
    folder: Path, records: list[StepInputs], name: str = "example_input.txt"
) -> Path:
    """Write step inputs (one record per line: signature order, column-major)."""
    path = folder / name
    lines = []
    for record in records:
        flat = [np.asarray(v, dtype=float).ravel(order="F") for v in record.values()]
        lines.append(" ".join(f"{x:.17g}" for f in flat for x in f))
    path.write_text("\n".join(lines) + "\n")
    return path
