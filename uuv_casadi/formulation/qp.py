"""The incremental, slack-softened QLPV-MPC of one phase as one CasADi Function.

Prediction (PAPER.md §6). With the model frozen at p = x[k] and discretised to
x+ = A x + B0 u[k] + B1 u[k+1], the incremental model
    x[k+1] - x[k] = A (x[k] - x[k-1]) + B0 (u[k] - u[k-1]) + B1 (u[k+1] - u[k])
is written here in its equivalent absolute form
    x[j+1] = A x[j] + B0 u[j] + B1 u[j+1] + d,  d = x[k] - A x[k-1] - B0 u[k-1] - B1 u[k],
so everything constant over a step (the affine term a(p), the current, model offsets)
cancels, as in the paper. The decision variables are Nc moves dU plus one slack per soft
constraint family; after Nc moves the input is held (dU = 0).

Input timing. `u_end` is the input value the plant holds at t_k: for ZOH the last applied
command, for FOH the end of the last ramp. The plan is v_j = u_end + sum_{i<=j} dU_i.
ZOH applies u[k+j] = v_j. FOH applies the ramp u[k] = u_end -> u[k+1] = v_0, and the
predictor's U1 = S U0 shift structure is the u[j+1] term above.

Function signature (all dense, column-major):
    step(x[n], x_prev[n], u_start[5], u_end[5], ref[5 x Np], depth_limit[1 x Np],
         psi_ms, du_guess[5 x Nc])
      -> (du[5 x Nc], y_pred[5 x Np], x_pred[n x Np], slack[n_soft], residual)
`u_start` is the input at the start of the last interval (ZOH: = u_end). `residual` is
the largest constraint violation of the returned point (hard rows, and soft rows net of
their slack): the caller checks it rather than trusting a solver's status flag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from uuv_casadi.discretisation.hold import Hold, discretise
from uuv_casadi.formulation.phase import PhaseSpec, QpSolver
from uuv_casadi.scheduling.qlpv import POSE_INDEX, ControllerModel

STEP_INPUTS = ("x", "x_prev", "u_start", "u_end", "ref", "depth_limit", "psi_ms", "du_guess")
STEP_OUTPUTS = ("du", "y_pred", "x_pred", "slack", "residual")


@dataclass(frozen=True)
class StepProblem:
    """Dimensions and the hard limits the formulation was built with."""

    n_states: int
    n_inputs: int
    horizon: int
    moves: int
    soft_families: tuple[str, ...]
    allocation_pinv: np.ndarray
    max_thrust_N: float


def build_step_function(
    name: str,
    model: ControllerModel,
    phase: PhaseSpec,
    allocation_pinv: np.ndarray,
    max_thrust_N: float,
    backend: str = "qp",
) -> tuple[ca.Function, StepProblem]:
    """Formulate one phase with `casadi.Opti`; backend 'qp' (phase.solver) or 'ipopt'."""
    n, m, horizon, moves = model.n_states, model.n_inputs, phase.horizon, phase.moves
    cons = phase.constraints
    opti = ca.Opti() if backend == "ipopt" else ca.Opti("conic")
    x = opti.parameter(n)
    x_prev = opti.parameter(n)
    u_start = opti.parameter(m)
    u_end = opti.parameter(m)
    ref = opti.parameter(5, horizon)
    depth_limit = opti.parameter(1, horizon)
    psi_ms = opti.parameter()
    du = opti.variable(m, moves)
    families = cons.soft_families
    slack = opti.variable(len(families)) if families else ca.MX.zeros(0, 1)

    disc = discretise(
        model.a_matrix(x),
        model.b_matrix(x),
        phase.dt,
        phase.hold,
        phase.discretisation,
        phase.exact_substeps,
    )
    offset = x - disc.A @ x_prev - disc.B0 @ u_start - disc.B1 @ u_end
    plan = [u_end]
    for j in range(moves):
        plan.append(plan[-1] + du[:, j])
    plan = plan[1:]

    def applied(j: int):
        """Input at the start of prediction interval j (ZOH: the held value)."""
        if phase.hold is Hold.FOH:
            return u_end if j == 0 else plan[min(j - 1, moves - 1)]
        return plan[min(j, moves - 1)]

    states = []
    state = x
    for j in range(horizon):
        state = disc.A @ state + disc.B0 @ applied(j) + offset
        if phase.hold is Hold.FOH:
            state = state + disc.B1 @ plan[min(j, moves - 1)]
        states.append(state)
    x_pred = ca.horzcat(*states)
    y_pred = x_pred[list(POSE_INDEX), :]

    weights = ca.DM(phase.output_weights)
    err = y_pred - ref
    cost = ca.sum2(ca.sum1(weights * err**2))
    cost += phase.move_weight * ca.sumsqr(du)
    if families:
        cost += phase.slack_weight * ca.sumsqr(slack) + phase.slack_linear_weight * ca.sum1(slack)
    opti.minimize(cost)

    rows_hard, rows_soft = [], []
    if cons.thrust:
        pinv = ca.DM(allocation_pinv)
        thrust = ca.vec(ca.horzcat(*[pinv @ v for v in plan]))
        opti.subject_to(opti.bounded(-max_thrust_N, thrust, max_thrust_N))
        rows_hard += [thrust - max_thrust_N, -thrust - max_thrust_N]
    for i, fam in enumerate(families):
        for g in _soft_rows(fam, y_pred, ref, depth_limit, psi_ms, phase):
            opti.subject_to(g <= slack[i])
            rows_soft.append(g - slack[i])
        opti.subject_to(slack[i] >= 0)
        rows_hard.append(-slack[i])

    if backend == "ipopt":
        opti.solver(
            "ipopt",
            {"print_time": False},
            {"print_level": 0, "tol": 1e-12, "acceptable_tol": 1e-12, "max_iter": 500},
        )
    elif phase.solver is QpSolver.DAQP:
        opti.solver("daqp", {"error_on_fail": False, "print_time": False})
    else:
        opti.solver(
            "qrqp",
            {
                "error_on_fail": False,
                "print_iter": False,
                "print_header": False,
                "print_info": False,
                "print_time": False,
                "max_iter": 200,
            },
        )

    residual = ca.mmax(ca.vertcat(*[ca.vec(r) for r in rows_hard + rows_soft], ca.DM(-1.0)))
    du_guess = du  # Opti: a decision variable as input is its initial guess
    fn = opti.to_function(
        name,
        [x, x_prev, u_start, u_end, ref, depth_limit, psi_ms, du_guess],
        [du, y_pred, x_pred, slack if families else ca.MX.zeros(0, 1), ca.fmax(residual, 0)],
        list(STEP_INPUTS),
        list(STEP_OUTPUTS),
    )
    problem = StepProblem(n, m, horizon, moves, families, np.asarray(allocation_pinv), max_thrust_N)
    return fn, problem


def _soft_rows(fam: str, y_pred, ref, depth_limit, psi_ms, phase: PhaseSpec) -> list:
    """Linear row vectors g of one soft family; the constraint is g <= slack."""
    cons = phase.constraints
    if fam == "depth":
        return [y_pred[2, :] - (depth_limit - cons.depth_margin_m)]
    if fam == "pitch":
        bound = math.radians(cons.pitch_max_deg)
        return [y_pred[3, :] - bound, -y_pred[3, :] - bound]
    if fam == "heading":
        bound = math.radians(cons.heading_error_max_deg)
        err = y_pred[4, :] - psi_ms
        return [err - bound, -err - bound]
    dx, dy = y_pred[0, :] - ref[0, :], y_pred[1, :] - ref[1, :]
    c, s = ca.cos(psi_ms), ca.sin(psi_ms)
    x_rel, y_rel = c * dx + s * dy, -s * dx + c * dy
    gap = cons.cone_apex_offset_m - x_rel
    slope = math.tan(math.radians(cons.cone_half_angle_deg))
    return [-gap, y_rel - slope * gap, -y_rel - slope * gap]
