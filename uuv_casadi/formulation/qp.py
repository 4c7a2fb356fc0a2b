"""The incremental, slack-softened QLPV-MPC of one phase as one CasADi Function.

Prediction (PAPER.md §6). With the model frozen at p = x[k] and discretised to
x+ = A x + B0 u[k] + B1 u[k+1], the incremental model
    x[k+1] - x[k] = A (x[k] - x[k-1]) + B0 (u[k] - u[k-1]) + B1 (u[k+1] - u[k])
is written here in its equivalent absolute form
    x[j+1] = A x[j] + B0 u[j] + B1 u[j+1] + d,  d = x[k] - A x[k-1] - B0 u[k-1] - B1 u[k],
so everything constant over a step (the affine term a(p), the current, model offsets)
cancels, as in the paper. Beyond the paper, the one-step residual d can be low-pass
filtered, d = g d_raw + (1 - g) d_prev with gain g = `d_gain` in (0, 1] (g = 1 is the
paper's model): measurement noise enters d_raw directly and, through the prediction, grows
with the horizon, so a filtered d keeps offset-free tracking with far less noise.
The decision variables are Nc moves dU plus one slack per soft
constraint family; after Nc moves the input is held (dU = 0).

Input timing. `u_end` is the input value the plant holds at t_k: for ZOH the last applied
command, for FOH the end of the last ramp. The plan is v_j = u_end + sum_{i<=j} dU_i.
ZOH applies u[k+j] = v_j. FOH applies the ramp u[k] = u_end -> u[k+1] = v_0, and the
predictor's U1 = S U0 shift structure is the u[j+1] term above.

Two formulations of the same problem. The production one condenses the prediction
(`condensed_prediction`: vec(Y) = free + Theta vec(dU)) and hands the explicit dense QP
(H, g, A) to CasADi's conic interface (DAQP or qrqp): building H and A by hand is 2-3x
cheaper per step than letting `casadi.Opti` derive them by AD. The reference one
(`Formulation.IPOPT_REFERENCE`) is written with `casadi.Opti` on the *uncondensed*
one-step recursion and solved by IPOPT, so agreement between the two also checks the
condensing.

The Function's signature is `formulation.signature` (`StepInputs` -> `StepOutputs`).
`u_start` is the input at the start of the last interval (ZOH: = u_end). `residual` is
the largest constraint violation of the returned point (hard rows, and soft rows net of
their slack): the caller checks it rather than trusting a solver's status flag.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import Enum

import casadi as ca
import numpy as np

from uuv_casadi.discretisation.hold import DiscreteModel, Hold, discretise
from uuv_casadi.formulation.phase import PhaseSpec, QpSolver
from uuv_casadi.formulation.signature import StepInputs, StepOutputs, step_function
from uuv_casadi.formulation.soft_constraints import (
    RowContext,
    SoftFamily,
    active_families,
    soft_rows,
)
from uuv_casadi.model.layout import N_OUTPUTS, StateLayout
from uuv_casadi.scheduling.qlpv import ControllerModel

_LARGEST_FLOAT = float(np.finfo(float).max)
#: QP data beyond this magnitude is not a physical problem (an overflow on the way) [-].
QP_DATA_LIMIT = 1e100


class Formulation(str, Enum):
    """How a phase's step is posed and solved.

    CONDENSED_QP: the condensed QP, solved by the phase's QP solver (the production one);
    IPOPT_REFERENCE: the same problem uncondensed, written with Opti, solved by IPOPT;
    NMPC: the same cost and constraints on the nonlinear model, IPOPT.
    """

    CONDENSED_QP = "qp"
    IPOPT_REFERENCE = "ipopt"
    NMPC = "nmpc"


@dataclass(frozen=True)
class StepProblem:
    """Dimensions, the state layout and the hard limits the formulation was built with."""

    layout: StateLayout
    n_inputs: int
    horizon: int
    moves: int
    soft_families: tuple[SoftFamily, ...]
    allocation_pinv: np.ndarray
    max_thrust_N: float

    @property
    def n_states(self) -> int:
        return self.layout.size


@dataclass(frozen=True)
class _Symbols:
    """The step's symbolic inputs, the discretised model at p = x and the filtered
    one-step residual d, which every formulation shares."""

    inputs: StepInputs[ca.MX]
    disc: DiscreteModel
    offset: ca.MX


def build_step_function(
    name: str,
    model: ControllerModel,
    phase: PhaseSpec,
    allocation_pinv: np.ndarray,
    max_thrust_N: float,
    formulation: Formulation = Formulation.CONDENSED_QP,
) -> tuple[ca.Function, StepProblem]:
    """One phase's step Function, posed as `formulation` says."""
    problem = StepProblem(
        model.layout,
        model.n_inputs,
        phase.horizon,
        phase.moves,
        active_families(phase.constraints),
        np.asarray(allocation_pinv),
        max_thrust_N,
    )
    build = {
        Formulation.CONDENSED_QP: _condensed_formulation,
        Formulation.IPOPT_REFERENCE: _reference_formulation,
        Formulation.NMPC: _nonlinear_formulation,
    }[Formulation(formulation)]
    fn = build(name, model, phase, problem)
    return fn, problem


def _input_shapes(model: ControllerModel, phase: PhaseSpec) -> dict[str, tuple[int, int]]:
    n, m, horizon, moves = model.n_states, model.n_inputs, phase.horizon, phase.moves
    return {
        "x": (n, 1), "x_prev": (n, 1), "u_start": (m, 1), "u_end": (m, 1),
        "ref": (N_OUTPUTS, horizon), "depth_limit": (1, horizon), "psi_ms": (1, 1),
        "du_guess": (m, moves), "d_prev": (n, 1), "d_gain": (1, 1), "current": (3, 1),
    }  # fmt: skip


def _symbols(model: ControllerModel, phase: PhaseSpec, opti: ca.Opti | None = None) -> _Symbols:
    shapes = _input_shapes(model, phase)
    if opti is None:
        inputs = StepInputs(**{k: ca.MX.sym(k, *shape) for k, shape in shapes.items()})
    else:  # the moves are Opti's decision variables; their guess is the initial point
        inputs = StepInputs(
            **{
                k: opti.variable(*shape) if k == "du_guess" else opti.parameter(*shape)
                for k, shape in shapes.items()
            }
        )
    disc = discretise(
        model.a_matrix(inputs.x, inputs.current),
        model.b_matrix(inputs.x),
        phase.dt,
        phase.hold,
        phase.discretisation,
        phase.exact_substeps,
    )
    raw = inputs.x - disc.A @ inputs.x_prev - disc.B0 @ inputs.u_start - disc.B1 @ inputs.u_end
    offset = inputs.d_gain * raw + (1 - inputs.d_gain) * inputs.d_prev
    return _Symbols(inputs, disc, offset)


def _plan_matrix(moves: int) -> ca.DM:
    """dU (m x Nc) @ this = cumulative moves, so the plan is u_end + dU @ triu(1)."""
    return ca.DM(np.triu(np.ones((moves, moves))))


def _condensed_formulation(name, model, phase: PhaseSpec, problem: StepProblem) -> ca.Function:
    m, horizon, moves = model.n_inputs, phase.horizon, phase.moves
    n_du = m * moves
    families = problem.soft_families
    sym = _symbols(model, phase)
    inp = sym.inputs
    free, theta, toeplitz = condensed_prediction(
        sym.disc, model.output_matrix, inp.x, sym.offset, inp.u_end, horizon, moves
    )
    weights = ca.diag(ca.repmat(ca.DM(phase.output_weights), horizon, 1))  # sparse
    hess = 2 * toeplitz_hessian(toeplitz, phase.output_weights, horizon, moves)
    hess = hess + 2 * phase.move_weight * ca.DM.eye(n_du)
    grad = 2 * theta.T @ (weights @ (free - ca.vec(inp.ref)))

    rows, lower, upper = [], [], []
    if phase.constraints.thrust:
        pinv_plan = ca.DM(np.kron(_plan_matrix(moves).full().T, problem.allocation_pinv))
        held = ca.repmat(ca.DM(problem.allocation_pinv) @ inp.u_end, moves, 1)
        rows.append(ca.horzcat(pinv_plan, ca.DM.zeros(pinv_plan.shape[0], len(families))))
        lower.append(-_thrust_bounds(problem) - held)
        upper.append(_thrust_bounds(problem) - held)
    steps = constrained_steps(phase)
    free_y = ca.reshape(free, N_OUTPUTS, horizon)[:, steps]
    theta_y = ca.horzcat(
        *[ca.reshape(theta[:, k], N_OUTPUTS, horizon)[:, steps] for k in range(n_du)]
    )
    affine = RowContext(phase.constraints, inp.psi_ms, inp.ref[:, steps], inp.depth_limit[:, steps])
    linear_only = RowContext(phase.constraints, inp.psi_ms)
    for i, fam in enumerate(families):
        base = soft_rows(fam, free_y, affine)
        linear = soft_rows(fam, theta_y, linear_only)
        base = ca.vertcat(*[ca.vec(g) for g in base])
        linear = ca.vertcat(*[ca.reshape(g, len(steps), n_du) for g in linear])
        indicator = ca.DM.zeros(base.shape[0], len(families))
        indicator[:, i] = -1
        rows.append(ca.horzcat(linear, indicator))
        lower.append(-ca.inf * ca.DM.ones(base.shape[0]))
        upper.append(-base)
    n_z = n_du + len(families)
    h_full = ca.diagcat(hess, 2 * phase.slack_weight * ca.DM.eye(len(families)))
    g_full = ca.vertcat(grad, phase.slack_linear_weight * ca.DM.ones(len(families)))
    a_full = ca.vertcat(*rows) if rows else ca.DM.zeros(0, n_z)
    lba = ca.vertcat(*lower) if lower else ca.DM.zeros(0)
    uba = ca.vertcat(*upper) if upper else ca.DM.zeros(0)
    lbx = ca.vertcat(-ca.inf * ca.DM.ones(n_du), ca.DM.zeros(len(families)))
    ubx = ca.inf * ca.DM.ones(n_z)

    qp = ca.conic(
        f"{name}_qp",
        phase.solver.value,
        {"h": ca.Sparsity.dense(n_z, n_z), "a": ca.Sparsity.dense(a_full.shape[0], n_z)},
        _solver_options(phase),
    )
    x0 = ca.vertcat(ca.vec(inp.du_guess), ca.DM.zeros(len(families)))
    h_dense, a_dense = ca.densify(h_full), ca.densify(a_full)
    # Never hand the solver NaN, inf, absurd magnitudes or crossed bounds: such a step
    # skips the QP (z = 0), and its residual is +inf (the caller then falls back). Every
    # entry of Theta reaches a diagonal entry of H (sum of squares), so diag(H), g, the
    # bounds and the inputs cover all of the QP's data at a fraction of checking H and A.
    data = ca.vertcat(ca.diag(h_dense), g_full, ca.vec(inp.du_guess))
    ill_posed = ca.logic_or(_any_beyond(data, QP_DATA_LIMIT), _any_crossed(lba, uba))
    z = _skippable(qp)(
        ill_posed, h_dense, g_full, a_dense, lba, uba, lbx, ubx, x0,
        ca.DM.zeros(n_z), ca.DM.zeros(a_dense.shape[0]), ca.DM(), ca.DM(),
    )[0]  # fmt: skip
    du = ca.reshape(z[:n_du], m, moves)
    slack = z[n_du:]
    y_pred = ca.reshape(free + theta @ z[:n_du], N_OUTPUTS, horizon)
    violation = ca.vertcat(a_full @ z - uba, lba - a_full @ z, lbx - z, ca.DM(-1.0))
    residual = ca.fmax(ca.mmax(ca.if_else(violation == -ca.inf, -1.0, violation)), 0)
    residual = ca.if_else(ill_posed, ca.inf, residual)
    residual = _inf_unless_finite(residual, inp, [z, sym.offset])  # y_pred: from these
    return step_function(name, inp, StepOutputs(du, y_pred, slack, residual, sym.offset))


def _skippable(qp: ca.Function) -> ca.Function:
    """The QP behind a switch on a first input `skip`: nonzero returns zeros without calling
    the solver. Only the chosen branch runs, in the VM and in the generated C alike."""
    inputs = [ca.MX.sym(qp.name_in(i), qp.sparsity_in(i)) for i in range(qp.n_in())]
    zeros = [ca.DM.zeros(qp.sparsity_out(i)) for i in range(qp.n_out())]
    skipped = ca.Function(f"{qp.name()}_skipped", inputs, zeros, qp.name_in(), qp.name_out())
    return ca.Function.if_else(f"{qp.name()}_guarded", skipped, qp)


def _any_beyond(values: ca.MX, limit: float) -> ca.MX:
    """1 if any entry of the column `values` is NaN or beyond +-limit, else 0."""
    return ca.mmax(ca.if_else(ca.fabs(values) <= limit, 0, 1))


def _any_crossed(lower: ca.MX, upper: ca.MX) -> ca.MX:
    """1 if any pair of bounds is NaN, crossed (lower > upper), empty (upper = -inf, lower =
    +inf) or finite beyond QP_DATA_LIMIT, else 0; -inf / +inf alone is a one-sided row."""
    if lower.shape[0] == 0:
        return ca.DM(0)
    proper = ca.logic_and(lower <= upper, ca.logic_and(lower < ca.inf, upper > -ca.inf))
    sane = ca.logic_and(
        ca.logic_or(ca.fabs(lower) <= QP_DATA_LIMIT, lower == -ca.inf),
        ca.logic_or(ca.fabs(upper) <= QP_DATA_LIMIT, upper == ca.inf),
    )
    return ca.mmax(ca.if_else(ca.logic_and(proper, sane), 0, 1))


def _inf_unless_finite(residual: ca.MX, inp: StepInputs, outputs: list) -> ca.MX:
    """The residual, or +inf if any input or output is NaN or infinite: a NaN bound would
    otherwise drop its constraint silently, and a NaN answer pass the residual check (IEEE
    max ignores NaN). Written here so every backend, generated C included, agrees."""
    values = ca.vertcat(*[ca.vec(v) for v in inp.values()], *[ca.vec(o) for o in outputs])
    nonfinite = ca.mmax(ca.if_else(ca.fabs(values) <= _LARGEST_FLOAT, 0, 1))
    return ca.if_else(nonfinite > 0, ca.inf, residual)


def _thrust_bounds(problem: StepProblem) -> ca.DM:
    """max_thrust_N for every thruster of every move [N]."""
    return problem.max_thrust_N * ca.DM.ones(problem.allocation_pinv.shape[0] * problem.moves)


def _solver_options(phase: PhaseSpec) -> dict:
    if phase.solver is QpSolver.DAQP:
        return {"error_on_fail": False, "print_time": False}
    return {
        "error_on_fail": False,
        "print_iter": False,
        "print_header": False,
        "print_info": False,
        "print_time": False,
        "max_iter": 200,
    }


def _reference_formulation(name, model, phase: PhaseSpec, problem: StepProblem) -> ca.Function:
    """IPOPT on the uncondensed prediction (the one-step recursion), written with Opti."""
    return _opti_formulation(name, model, phase, problem, nonlinear=False)


def _nonlinear_formulation(name, model, phase: PhaseSpec, problem: StepProblem) -> ca.Function:
    """NMPC: the same cost, constraints and move blocking on the nonlinear model (RK4 per
    step, the input held or ramped as the phase's hold says), solved by IPOPT. The one-step
    residual of the nonlinear model plays the role of the incremental offset."""
    return _opti_formulation(name, model, phase, problem, nonlinear=True)


def _rk4_step(model, x, u0, u1, dt: float, current):
    """One RK4 step of x_dot = f(x, u(t)) with u linear from u0 to u1 over dt."""
    mid = (u0 + u1) / 2
    k1 = model.f(x, u0, current)
    k2 = model.f(x + dt / 2 * k1, mid, current)
    k3 = model.f(x + dt / 2 * k2, mid, current)
    k4 = model.f(x + dt * k3, u1, current)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _opti_formulation(name, model, phase, problem, nonlinear: bool) -> ca.Function:
    horizon, moves = phase.horizon, phase.moves
    families = problem.soft_families
    opti = ca.Opti()
    sym = _symbols(model, phase, opti)
    inp = sym.inputs
    offset = sym.offset
    du = inp.du_guess
    slack = opti.variable(len(families)) if families else ca.MX.zeros(0, 1)
    if nonlinear:
        foh = phase.hold is Hold.FOH
        u_prev_end = inp.u_end if foh else inp.u_start
        raw = inp.x - _rk4_step(model, inp.x_prev, inp.u_start, u_prev_end, phase.dt, inp.current)
        offset = inp.d_gain * raw + (1 - inp.d_gain) * inp.d_prev
        plan = [inp.u_end]
        for k in range(moves):
            plan.append(plan[-1] + du[:, k])
        states, state = [], inp.x
        for j in range(horizon):
            if foh:
                u0, u1 = plan[min(j, moves)], plan[min(j + 1, moves)]
            else:
                u0 = u1 = plan[min(j + 1, moves)]
            state = _rk4_step(model, state, u0, u1, phase.dt, inp.current) + offset
            states.append(state)
        x_pred = ca.horzcat(*states)
        tolerances = {"tol": 1e-6, "acceptable_tol": 1e-4, "max_iter": 100}
    else:
        x_pred = _rollout(sym.disc, inp.x, offset, inp.u_end, du, horizon, moves)
        tolerances = {"tol": 1e-12, "acceptable_tol": 1e-12, "max_iter": 500}
    y_pred = x_pred[[int(i) for i in model.layout.pose], :]
    err = y_pred - inp.ref
    cost = ca.sum2(ca.sum1(ca.DM(phase.output_weights) * err**2))
    cost += phase.move_weight * ca.sumsqr(du)
    if families:
        cost += phase.slack_weight * ca.sumsqr(slack) + phase.slack_linear_weight * ca.sum1(slack)
    opti.minimize(cost)
    rows = []
    if phase.constraints.thrust:
        plan_m = inp.u_end @ ca.DM.ones(1, moves) + du @ _plan_matrix(moves)
        thrust = ca.vec(ca.DM(problem.allocation_pinv) @ plan_m)
        opti.subject_to(opti.bounded(-problem.max_thrust_N, thrust, problem.max_thrust_N))
        rows += [thrust - problem.max_thrust_N, -thrust - problem.max_thrust_N]
    steps = constrained_steps(phase)
    for i, fam in enumerate(families):
        context = RowContext(
            phase.constraints, inp.psi_ms, inp.ref[:, steps], inp.depth_limit[:, steps]
        )
        rows_y = soft_rows(fam, y_pred[:, steps], context)
        for g in rows_y:
            opti.subject_to(ca.vec(g) <= slack[i])
            rows.append(ca.vec(g) - slack[i])
        opti.subject_to(slack[i] >= 0)
        rows.append(-slack[i])
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", **tolerances})
    residual = ca.fmax(ca.mmax(ca.vertcat(*rows, ca.DM(-1.0))), 0)
    inner = step_function(
        f"{name}_opti", inp, StepOutputs(du, y_pred, slack, residual, offset), opti
    )
    # The finiteness guard wraps the Opti function: inside it, a parameter the problem does
    # not use (e.g. d_prev at d_gain = 1) would be a free variable of the outputs.
    outer = StepInputs(**{k: ca.MX.sym(k, *s) for k, s in _input_shapes(model, phase).items()})
    result = StepOutputs(*inner(*outer.values()))
    guarded = _inf_unless_finite(result.residual, outer, result.values())
    return step_function(name, outer, dataclasses.replace(result, residual=guarded))


def condensed_prediction(disc, c_out, x, offset, u_end, horizon: int, moves: int):
    """Condensed prediction vec(Y) = free + Theta vec(dU) (PAPER.md §6).

    With G_l = C A^l, P_l = G_l B0, P'_l = G_l B1 and the cumulative sums Q_s = sum_{l<s} P_l,
    Q'_s = sum_{l<s} P'_l, S_j = sum_{l<j} G_l, the output at step j (1..Np) is
        y_j = G_j x + S_j (d + (B0 + B1) u_end) + sum_k Theta_jk dU_k,
        Theta_jk = Q_{j-k} (ZOH),   Theta_jk = Q_{j-k-1} + Q'_{j-k} (FOH, the U1 = S U0 shift),
    with Q_s = 0 for s <= 0. Only 5 x n products are formed, never powers of A.
    """
    m = disc.B0.shape[1]
    foh = disc.hold is Hold.FOH
    g = [ca.DM(c_out)]
    for _ in range(horizon):
        g.append(g[-1] @ disc.A)
    zero_block = ca.DM.zeros(N_OUTPUTS, m)
    q0, q1, s_cum = [zero_block], [zero_block], [ca.DM.zeros(*g[0].shape)]
    for ell in range(horizon):
        q0.append(q0[-1] + g[ell] @ disc.B0)
        if foh:
            q1.append(q1[-1] + g[ell] @ disc.B1)
        s_cum.append(s_cum[-1] + g[ell])
    drive = offset + (disc.B0 + disc.B1) @ u_end
    free = ca.vertcat(*[g[j] @ x + s_cum[j] @ drive for j in range(1, horizon + 1)])

    # Theta is block-Toeplitz: Theta_jk = R_{j-k}, R_0 = 0.
    toeplitz = [zero_block] + [(q0[s - 1] + q1[s]) if foh else q0[s] for s in range(1, horizon + 1)]

    def block(j: int, k: int):
        return toeplitz[j - k] if j > k else zero_block

    theta = ca.vertcat(
        *[ca.horzcat(*[block(j, k) for k in range(moves)]) for j in range(1, horizon + 1)]
    )
    return free, theta, toeplitz


def toeplitz_hessian(toeplitz: list, weights, horizon: int, moves: int):
    """Theta' W Theta from the Toeplitz blocks, O(Np Nc) 5x5 products instead of a dense
    (5 Nc x 5 Np) (5 Np x 5 Nc) product: H_{k,k+d} = sum_{s=d+1}^{Np-k} R_s' W R_{s-d}."""
    w = ca.diag(ca.DM(weights))
    weighted = [w @ r for r in toeplitz]
    blocks = [[None] * moves for _ in range(moves)]
    for lag in range(moves):
        partial = [None] * (horizon + 1)
        acc = ca.DM.zeros(N_OUTPUTS, N_OUTPUTS)
        for s in range(lag + 1, horizon + 1):
            acc = acc + toeplitz[s].T @ weighted[s - lag]
            partial[s] = acc
        for k in range(moves - lag):
            h = partial[horizon - k]
            blocks[k][k + lag] = h
            blocks[k + lag][k] = h.T
    return ca.vertcat(*[ca.horzcat(*row) for row in blocks])


def _rollout(disc, x, offset, u_end, du, horizon: int, moves: int):
    """Predicted states x_1..x_Np (n x Np) for given moves, by the one-step recursion."""
    plan = [u_end]
    for k in range(moves):
        plan.append(plan[-1] + du[:, k])
    foh = disc.hold is Hold.FOH
    states, state = [], x
    for j in range(horizon):
        if foh:
            u0, u1 = plan[min(j, moves)], plan[min(j + 1, moves)]
            state = disc.A @ state + disc.B0 @ u0 + disc.B1 @ u1 + offset
        else:
            state = disc.A @ state + disc.B0 @ plan[min(j + 1, moves)] + offset
        states.append(state)
    return ca.horzcat(*states)


def constrained_steps(phase: PhaseSpec) -> list[int]:
    """Horizon indices (0-based) where output constraints are imposed: every
    `constraint_stride`-th step, always including the last one."""
    stride = phase.constraint_stride
    return list(range(phase.horizon - 1, -1, -stride))[::-1]
