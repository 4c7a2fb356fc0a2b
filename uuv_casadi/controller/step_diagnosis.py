"""Why a controller step failed: one `SolveStatus` word per failed step.

A failed step (`MpcController`'s command rule) says only that it fell back. To say why,
the failed step's inputs are taken apart after the fact, in this process, with the
phase's own pieces: the prologue's discrete model (A, B0, B1) at p = x, the condensed QP
(`QpParts.qp_data`, whose `skip` flag marks data the solver is never handed), and the
QP solved once more by the phase's conic solver for its exit flag. Nothing of this runs
on a successful step, so a run without failures computes exactly what it did before.
"""

from __future__ import annotations

import functools
import math
from enum import Enum

import casadi as ca
import numpy as np

from uuv_casadi.codegen.abi import RuntimeStatus
from uuv_casadi.formulation.phase import QpSolver
from uuv_casadi.formulation.signature import StepInputs
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE, PhaseSolver


class SolveStatus(str, Enum):
    """What a controller step's solve came to (metrics.json's `solver_failure_statuses`).

    SOLVED: applied. INPUT_REFUSED: a measurement or reference not finite or beyond the
    input limit (nothing solved). NON_FINITE_MODEL: the discretised model (A, B0, B1) at
    the step's state is not finite. NON_FINITE_QP: the QP's data are not finite, absurd
    or have crossed bounds (never handed to the solver). SETUP_FAILED: the compiled step
    could not set the QP up. INFEASIBLE, ITERATION_LIMIT: DAQP's exit flags -1 and -4;
    SOLVER_FAILED: any other unsuccessful exit (cycling, unbounded, an IPOPT failure) or a
    solver that raised. NON_FINITE_ANSWER: the answer (du or the residual) is not finite.
    RESIDUAL: the solver's answer breaks the constraints by more than RESIDUAL_TOLERANCE.
    FALLBACK: the C runtime fell back without saying more (SIL, PIL).
    """

    SOLVED = "solved"
    INPUT_REFUSED = "input_refused"
    NON_FINITE_MODEL = "non_finite_model"
    NON_FINITE_QP = "non_finite_qp"
    SETUP_FAILED = "setup_failed"
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration_limit"
    SOLVER_FAILED = "solver_failed"
    NON_FINITE_ANSWER = "non_finite_answer"
    RESIDUAL = "residual"
    FALLBACK = "fallback"


#: DAQP's exit flags (daqp/include/constants.h) that have their own word.
_DAQP_EXIT = {-1: SolveStatus.INFEASIBLE, -4: SolveStatus.ITERATION_LIMIT}


def answer_status(du: np.ndarray, residual: float) -> SolveStatus:
    """The status of a step's answer by itself: SOLVED, NON_FINITE_ANSWER or RESIDUAL."""
    if not (np.isfinite(du).all() and math.isfinite(residual)):
        return SolveStatus.NON_FINITE_ANSWER
    return SolveStatus.SOLVED if residual <= RESIDUAL_TOLERANCE else SolveStatus.RESIDUAL


def diagnose(solver: PhaseSolver, inputs: StepInputs, seen: SolveStatus) -> SolveStatus:
    """Why `solver`'s step on `inputs` failed, `seen` being what the call itself showed
    (the answer's `answer_status`, or SOLVER_FAILED / SETUP_FAILED for a call that
    raised). The first of: a non-finite model, non-finite QP data, the solver's own
    unsuccessful exit; else `seen`. A formulation without the condensed QP's parts (IPOPT,
    NMPC) is judged by `seen` alone."""
    problem = solver.problem
    if problem.kernels is None or problem.qp_parts is None:
        return seen
    values = inputs.as_dict()
    prologue = problem.kernels.prologue(
        *(values[k] for k in ("x", "x_prev", "u_start", "u_end", "d_prev", "d_gain", "current"))
    )
    if not all(np.isfinite(np.asarray(m)).all() for m in prologue[:3]):
        return SolveStatus.NON_FINITE_MODEL
    parts = problem.qp_parts
    data = parts.qp_data(*inputs.values())
    m_t, f, lower, upper, skip = (np.asarray(d, dtype=float) for d in data[:5])
    if float(skip.flat[0]) != 0 or not np.isfinite(m_t).all() or not np.isfinite(f).all():
        return SolveStatus.NON_FINITE_QP
    n_z = parts.n_z
    qp = _conic(solver.spec.solver, n_z, parts.n_rows)
    qp(
        h=ca.DM.eye(n_z), g=f, a=m_t.T, lbx=lower[:n_z],
        ubx=upper[:n_z], lba=lower[n_z:], uba=upper[n_z:],
    )  # fmt: skip
    stats = qp.stats()
    if stats.get("success", False):
        return seen
    flag = stats.get("return_status")
    if solver.spec.solver is QpSolver.DAQP and isinstance(flag, int):
        return _DAQP_EXIT.get(flag, SolveStatus.SOLVER_FAILED)
    return SolveStatus.SOLVER_FAILED


def runtime_status(ok: bool, flags: int, residual: float) -> SolveStatus:
    """The C runtime's step (SIL, PIL) in the same words, from what crosses the frame: its
    status flags (`RuntimeStatus`: REJECTED is an input refused) and the answer's residual
    (beyond the tolerance: RESIDUAL); any other failed step is FALLBACK (the runtime does
    not say more)."""
    if ok:
        return SolveStatus.SOLVED
    if flags & RuntimeStatus.REJECTED:
        return SolveStatus.INPUT_REFUSED
    if math.isfinite(residual) and residual > RESIDUAL_TOLERANCE:
        return SolveStatus.RESIDUAL
    return SolveStatus.FALLBACK


@functools.cache
def _conic(plugin: QpSolver, n_z: int, n_rows: int) -> ca.Function:
    """The phase's QP solver on the LDP form (identity Hessian), built once per shape."""
    options = {"error_on_fail": False, "print_time": False}
    if plugin is QpSolver.QRQP:
        options |= {"print_iter": False, "print_header": False, "print_info": False}
        options["max_iter"] = 200
    sparsity = {"h": ca.Sparsity.diag(n_z), "a": ca.Sparsity.dense(n_rows, n_z)}
    return ca.conic(f"diagnosis_{plugin.value}_{n_z}_{n_rows}", plugin.value, sparsity, options)
