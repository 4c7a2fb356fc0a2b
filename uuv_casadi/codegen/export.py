"""`uuv-casadi codegen`: one self-contained C folder per phase, for embedded targets.

Each ``OUT/<phase>/`` holds the generated step function (``.c``/``.h``), a Makefile (static
and shared library plus a timed example), ``main.c``, an example input and a README with
the signature and work-array sizes. Templates live in the repository's ``codegen/templates``.
"""

from __future__ import annotations

import string
import sys
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

import uuv_casadi
from uuv_casadi.codegen.compiler import CodegenError, casadi_dir, solver_library
from uuv_casadi.codegen.generate import work_sizes, write_c_sources
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import (
    INPUT_MEANING,
    OUTPUT_MEANING,
    STEP_INPUTS,
    STEP_OUTPUTS,
    StepInputs,
)
from uuv_casadi.formulation.solvers import PhaseSolver
from uuv_casadi.model.layout import N_INPUTS, N_OUTPUTS, POSE

#: Records in the export's example input.
EXAMPLE_STEPS = 20


class _Template(string.Template):
    delimiter = "@@"


def templates_dir() -> Path:
    """The C templates: the checkout's codegen/templates, or the installed share/ copy."""
    for candidate in (
        Path(__file__).resolve().parents[2] / "codegen" / "templates",
        Path(sys.prefix) / "share" / "uuv_casadi" / "codegen" / "templates",
    ):
        if (candidate / "main.c.in").is_file():
            return candidate
    raise CodegenError("the C templates (codegen/templates/*.in) are not installed")


def _render(name: str, values: dict) -> str:
    return _Template((templates_dir() / name).read_text()).substitute(values)


@dataclass(frozen=True)
class ExportedPhase:
    phase: Phase
    folder: Path
    sizes: dict[str, int]


def _shape(sp: ca.Sparsity) -> str:
    return f"{sp.size1()} x {sp.size2()}"


def export_phase(solver: PhaseSolver, folder: Path, config: str, key: str) -> ExportedPhase:
    """Write one phase's export folder."""
    fn = solver.function
    write_c_sources(fn, folder)
    sizes = work_sizes(fn)
    real, integer, pointer = 8, 8, 8
    spec = solver.spec
    lib = solver_library(spec.solver)
    if lib.needs_library:
        solver_vars = (
            "# DAQP from the casadi wheel; for another CPU build DAQP (github.com/darnstrom/daqp,\n"
            "# plain C) for it and point these at its headers and libdaqpstat.a.\n"
            f"CASADI_DIR ?= {casadi_dir()}\n"
            "SOLVER_INC ?= -I$(CASADI_DIR)/include\n"
            "SOLVER_LIB ?= $(CASADI_DIR)/libdaqpstat.a\n"
        )
        needs_note = " and DAQP (the casadi wheel's headers and libdaqpstat.a)"
        build_note = (
            "The QP solver is DAQP. The Makefile takes its headers and `libdaqpstat.a` "
            f"from the casadi wheel (`CASADI_DIR = {casadi_dir()}`); the built libraries "
            "then depend on libc and libm only. **For another CPU**, compile DAQP's C "
            "sources (github.com/darnstrom/daqp, no dependencies) for the target and run "
            "`make CC=<cross-cc> SOLVER_INC=-I<daqp>/include SOLVER_LIB=<daqp>/libdaqpstat.a`. "
            "Link `libdaqpstat.a` next to the static library in your firmware."
        )
    else:
        solver_vars = "SOLVER_INC =\nSOLVER_LIB =\n"
        needs_note = " (the qrqp solver is generated C: nothing else to link)"
        build_note = (
            "The QP solver is CasADi's qrqp, generated into the C file: nothing to link "
            "but libm. For another CPU: `make CC=<cross-cc>`."
        )
    in_nnz = [fn.sparsity_in(i).nnz() for i in range(fn.n_in())]
    out_nnz = [fn.sparsity_out(i).nnz() for i in range(fn.n_out())]
    values = {
        "symbol": solver.symbol,
        "phase": solver.phase.value,
        "needs_note": needs_note,
        "solver_vars": solver_vars,
        "sz_arg": sizes["sz_arg"],
        "sz_res": sizes["sz_res"],
        "sz_iw": sizes["sz_iw"],
        "sz_iw_alloc": max(1, sizes["sz_iw"]),
        "sz_w": sizes["sz_w"],
        "sz_arg_bytes": sizes["sz_arg"] * pointer,
        "sz_res_bytes": sizes["sz_res"] * pointer,
        "sz_iw_bytes": sizes["sz_iw"] * integer,
        "sz_w_bytes": sizes["sz_w"] * real,
        "n_in_values": sum(in_nnz),
        "n_out_values": sum(out_nnz),
        "n_inputs": solver.problem.n_inputs,
        "residual_index": STEP_OUTPUTS.index("residual"),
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
    }
    for template, target in (
        ("Makefile.in", "Makefile"),
        ("main.c.in", "main.c"),
        ("README.md.in", "README.md"),
    ):
        (folder / target).write_text(_render(template, values))
    return ExportedPhase(solver.phase, folder, sizes)


def example_inputs(solver: PhaseSolver, count: int = EXAMPLE_STEPS) -> list[StepInputs]:
    """A short deterministic set of step inputs, no simulation needed: the UUV at rest at
    6 m depth, heading 0, asked to reach a target 0.5-4 m ahead, abeam and below it, with
    a heading change of up to 0.2 rad, the deck 6 m below the target, in a 0.5 kn current
    (NED [0.18, 0.18, 0] m/s)."""
    problem, spec = solver.problem, solver.spec
    layout, pose = problem.layout, POSE
    horizon, moves = spec.horizon, spec.moves
    records = []
    for k in range(count):
        share = (k + 1) / count
        x = np.zeros(layout.size)
        x[layout.position] = (0.0, 0.0, 6.0)
        target = np.zeros(N_OUTPUTS)
        target[pose.position] = (4.0 * share, 2.0 * share - 1.0, 6.0 + 1.5 * share)
        target[pose["psi"]] = 0.2 * share
        records.append(
            StepInputs(
                x=x,
                x_prev=x,
                u_start=np.zeros(N_INPUTS),
                u_end=np.zeros(N_INPUTS),
                ref=np.tile(target[:, None], (1, horizon)),
                depth_limit=np.full((1, horizon), target[pose["z"]] + 6.0),
                psi_ms=float(target[pose["psi"]]),
                du_guess=np.zeros((N_INPUTS, moves)),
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
