"""Write a phase's step as C: CasADi's code generator, plus the DAQP glue for DAQP phases.

A DAQP phase is three files: ``<symbol>_parts.c`` (qp_data and post, generated), and
``<symbol>.c``/``.h`` rendered from ``codegen/templates/step.*.in``, the step with
CasADi's calling convention that calls DAQP on the caller's work array (`step_layout`
places every array). A qrqp phase is the composed step Function generated whole (CasADi
generates qrqp itself). Either way the result links with libm (and DAQP's sources).
"""

from __future__ import annotations

import string
import sys
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.formulation.condensing import QpParts
from uuv_casadi.formulation.phase import QpSolver
from uuv_casadi.formulation.signature import STEP_INPUTS, STEP_OUTPUTS
from uuv_casadi.formulation.solvers import PhaseSolver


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


def render(name: str, values: dict) -> str:
    """A template of codegen/templates with its @@ placeholders filled."""
    return _Template((templates_dir() / name).read_text()).substitute(values)


@dataclass(frozen=True)
class StepLayout:
    """Where the DAQP step keeps everything, in entries of w (doubles) and iw.

    Persistent regions (the QP in LDP form and its solution) come first; the scratch region
    after them is shared by qp_data's work, DAQP's workspace and post's work, which never
    live at the same time. DAQP's M is the problem's M itself: with no Hessian, DAQP copies
    A into M and normalises its rows, so the two may be one array. DAQP's integer arrays
    (two constraint senses and the working set) open iw, packed two ints per casadi_int.
    """

    doubles: tuple[tuple[str, int, int], ...]  # (name, offset, size)
    sz_arg: int
    sz_res: int
    sz_iw: int
    sz_w: int
    iw_scratch: int
    w_scratch: int
    qp_sizes: dict[str, int]
    daqp_doubles: int

    def c_defines(self) -> str:
        lines = [f"#define W_{name} {offset}" for name, offset, _ in self.doubles]
        lines += [
            f"#define W_SCRATCH {self.w_scratch}",
            "#define IW_INTS 0",
            f"#define IW_SCRATCH {self.iw_scratch}",
        ]
        return "\n".join(lines)


def step_layout(parts: QpParts, n_states: int) -> StepLayout:
    """The DAQP step's memory map (see `StepLayout`)."""
    n, rows = parts.n_z, parts.n_rows
    con = n + rows
    persistent = [
        ("M", n * rows), ("F", n), ("LOWER", con), ("UPPER", con), ("SKIP", 1),
        ("RINV", n * n), ("OFFSET", n_states), ("Y", n),
    ]  # fmt: skip
    daqp = [
        ("DUPPER", con), ("DLOWER", con), ("SCALING", con), ("V", n), ("LAM", n + 1),
        ("LAM_STAR", n + 1), ("D", n + 1), ("XLDL", n + 1), ("ZLDL", n + 1),
        ("L", (n + 1) * (n + 2) // 2), ("U", n), ("XOLD", n),
    ]  # fmt: skip
    doubles, offset = [], 0
    for name, size in persistent:
        doubles.append((name, offset, size))
        offset += size
    w_scratch = offset
    for name, size in daqp:
        doubles.append((name, offset, size))
        offset += size
    daqp_doubles = offset - w_scratch
    subs = (parts.qp_data, parts.post)
    qp_sizes = {
        "qp_sz_w": int(parts.qp_data.sz_w()),
        "post_sz_w": int(parts.post.sz_w()),
    }
    scratch = max(daqp_doubles, *(int(f.sz_w()) for f in subs))
    ints = 2 * con + n + 1
    iw_scratch = (ints + 1) // 2
    return StepLayout(
        doubles=tuple(doubles),
        sz_arg=len(STEP_INPUTS) + max(int(f.sz_arg()) for f in subs),
        sz_res=len(STEP_OUTPUTS) + max(int(f.sz_res()) for f in subs),
        sz_iw=iw_scratch + max(int(f.sz_iw()) for f in subs),
        sz_w=w_scratch + scratch,
        iw_scratch=iw_scratch,
        w_scratch=w_scratch,
        qp_sizes=qp_sizes,
        daqp_doubles=daqp_doubles,
    )


def uses_daqp_glue(solver: PhaseSolver) -> bool:
    return solver.spec.solver is QpSolver.DAQP and solver.problem.qp_parts is not None


def write_step_sources(solver: PhaseSolver, folder: Path) -> list[Path]:
    """Write the phase's C sources into `folder`; returns the .c files to compile."""
    folder.mkdir(parents=True, exist_ok=True)
    symbol = solver.symbol
    if not uses_daqp_glue(solver):
        return [generate_c(f"{symbol}.c", [solver.function], folder)]
    parts = solver.problem.qp_parts
    layout = step_layout(parts, solver.problem.n_states)
    sources = [generate_c(f"{symbol}_parts.c", [parts.qp_data, parts.post], folder)]
    values = {
        "symbol": symbol,
        "phase": solver.phase.value,
        "guard": f"{symbol.upper()}_H",
        "n_in": len(STEP_INPUTS),
        "n_out": len(STEP_OUTPUTS),
        "n_in_minus_1": len(STEP_INPUTS) - 1,
        "n_out_minus_1": len(STEP_OUTPUTS) - 1,
        "n_z": parts.n_z,
        "n_con": parts.n_z + parts.n_rows,
        "layout": layout.c_defines(),
        "sz_arg": layout.sz_arg,
        "sz_res": layout.sz_res,
        "sz_iw": layout.sz_iw,
        "sz_w": layout.sz_w,
    }
    (folder / f"{symbol}.h").write_text(render("step.h.in", values))
    step = folder / f"{symbol}.c"
    step.write_text(render("step.c.in", values))
    return [step, *sources]


def generate_c(filename: str, functions: list[ca.Function], folder: Path) -> Path:
    """Write `functions` as one C file (with its header) into `folder`; returns the .c."""
    gen = ca.CodeGenerator(filename, {"with_header": True})
    for function in functions:
        gen.add(function)
    gen.generate(f"{folder}/")
    return folder / filename


def work_sizes(function: ca.Function) -> dict[str, int]:
    """Work-array entries of a Function: sz_arg, sz_res, sz_iw, sz_w."""
    return {
        "sz_arg": int(function.sz_arg()),
        "sz_res": int(function.sz_res()),
        "sz_iw": int(function.sz_iw()),
        "sz_w": int(function.sz_w()),
    }


def step_work_sizes(solver: PhaseSolver) -> dict[str, int]:
    """The work sizes of the step as generated (the glue's for DAQP phases)."""
    if not uses_daqp_glue(solver):
        return work_sizes(solver.function)
    layout = step_layout(solver.problem.qp_parts, solver.problem.n_states)
    return {"sz_arg": layout.sz_arg, "sz_res": layout.sz_res, "sz_iw": layout.sz_iw,
            "sz_w": layout.sz_w}  # fmt: skip
