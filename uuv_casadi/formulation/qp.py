"""The incremental, slack-softened QLPV-MPC of one phase as one CasADi Function.

Prediction (docs/paper.md §6). With the model frozen at p = x[k] and discretised to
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
(`formulation.condensing`: vec(Y) = free + Theta vec(dU), built by scalar kernels without
forming Theta) and hands the explicit dense QP, in DAQP's least-distance form, to CasADi's
conic interface (DAQP or qrqp): building it by hand is far cheaper per step than letting
`casadi.Opti` derive it by AD. The reference one
(`Formulation.IPOPT_REFERENCE`) is written with `casadi.Opti` on the *uncondensed*
one-step recursion and solved by IPOPT, so agreement between the two also checks the
condensing. Both take the rules they share (plan, hold, rollout, thrust rows, d) from
`formulation.prediction`.

The Function's signature is `formulation.signature` (`StepInputs` -> `StepOutputs`).
`u_start` is the input at the start of the last interval (ZOH: = u_end). `residual` is
the largest constraint violation of the returned point (hard rows, and soft rows net of
their slack): the caller checks it rather than trusting a solver's status flag.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import casadi as ca
import numpy as np

from uuv_casadi.discretisation.hold import DiscreteModel, Method, discretise
from uuv_casadi.formulation import prediction
from uuv_casadi.formulation.compact import CompactKernels, build_compact_kernels
from uuv_casadi.formulation.condensing import (
    POST_EXTRA_INPUTS,
    QP_OUTPUTS,
    QpParts,
    build_qp_parts,
    constrained_steps,
    discrete_model,
    inf_unless_finite,
)
from uuv_casadi.formulation.phase import PhaseSpec, QpSolver
from uuv_casadi.formulation.signature import (
    INPUT_LIMIT,
    StepInputs,
    StepOutputs,
    admissible,
    step_function,
)
from uuv_casadi.formulation.soft_constraints import (
    RowContext,
    SoftFamily,
    active_families,
    soft_rows,
)
from uuv_casadi.formulation.weights import ResolvedWeights
from uuv_casadi.model.derived import largest_force
from uuv_casadi.model.layout import ControlLayout, StateLayout
from uuv_casadi.scheduling.qlpv import ControllerModel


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
    """Dimensions, the state layout and the hard limits the formulation was built with:
    thrust_lower_N <= allocation_pinv @ u <= thrust_upper_N for every planned input u, one
    limit per thruster and sign [N] (lower <= 0 <= upper)."""

    layout: StateLayout
    control: ControlLayout
    horizon: int
    moves: int
    soft_families: tuple[SoftFamily, ...]
    allocation_pinv: np.ndarray
    thrust_lower_N: np.ndarray
    thrust_upper_N: np.ndarray
    #: The cost's weights, resolved for this vehicle (`formulation.weights`).
    weights: ResolvedWeights
    #: The condensed QP's two halves (`Formulation.CONDENSED_QP` only): what the C export
    #: compiles around DAQP.
    qp_parts: QpParts | None = None
    kernels: CompactKernels | None = None  # qp_parts cut for the compact C step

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
    thrust_lower_N: np.ndarray,
    thrust_upper_N: np.ndarray,
    formulation: Formulation = Formulation.CONDENSED_QP,
) -> tuple[ca.Function, StepProblem]:
    """One phase's step Function, posed as `formulation` says; the thrust limits [N] are
    one per row of `allocation_pinv` (ValueError unless lower <= 0 <= upper)."""
    pinv = np.asarray(allocation_pinv, dtype=float)
    lower, upper = (np.asarray(b, dtype=float) for b in (thrust_lower_N, thrust_upper_N))
    if lower.shape != (pinv.shape[0],) or upper.shape != (pinv.shape[0],):
        raise ValueError(
            f"expected {pinv.shape[0]} thrust limits a side, got {lower.shape} and {upper.shape}"
        )
    if not (np.all(lower <= 0) and np.all(upper >= 0)):
        raise ValueError(f"expected lower <= 0 <= upper [N], got {lower} and {upper}")
    authority = [largest_force(pinv[:, j], lower, upper) for j in range(pinv.shape[1])]
    problem = StepProblem(
        model.layout,
        model.control,
        phase.horizon,
        phase.moves,
        active_families(phase.constraints),
        pinv,
        lower,
        upper,
        phase.resolved_weights(model.control, authority),
    )
    return _formulated(name, model, phase, problem, Formulation(formulation))


def check_allocation(
    allocation_pinv: np.ndarray,
    thrust_lower_N: np.ndarray,
    thrust_upper_N: np.ndarray,
    shape: tuple[int, int] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pinv, lower, upper) as float arrays; ValueError (one line) unless pinv is a matrix
    (of `shape`, if given), the limits one pair per row of pinv, lower <= 0 <= upper [N],
    every value finite and within +-`INPUT_LIMIT` (`admissible`, as the C runtime's
    `uuv_controller_reconfigure` checks)."""
    pinv = np.asarray(allocation_pinv, dtype=float)
    lower, upper = (np.asarray(b, dtype=float) for b in (thrust_lower_N, thrust_upper_N))
    if pinv.ndim != 2 or (shape is not None and pinv.shape != tuple(shape)):
        raise ValueError(f"expected an allocation pinv of shape {shape}, got {pinv.shape}")
    if lower.shape != (pinv.shape[0],) or upper.shape != (pinv.shape[0],):
        raise ValueError(
            f"expected {pinv.shape[0]} thrust limits a side, got {lower.shape} and {upper.shape}"
        )
    if not admissible(pinv, lower, upper):  # the C runtime's rule too
        raise ValueError(
            f"expected a finite allocation pinv and thrust limits within +-{INPUT_LIMIT:g}"
        )
    if not (np.all(lower <= 0) and np.all(upper >= 0)):
        raise ValueError(f"expected lower <= 0 <= upper [N], got {lower} and {upper}")
    return pinv, lower, upper


def qp_thrust_limits(
    pinv: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The limits the QP's thrust rows are posed with [N]: the given ones, except for a
    unit whose row of pinv is exactly zero (failed: it gives no thrust whatever u), whose
    rows are met by every u and are posed unbounded (-inf, +inf): at its limits [0, 0] an
    all-zero row would be an equality the QP solver cannot activate. The C runtime's
    `uuv_controller_reconfigure` applies the same rule."""
    dead = ~np.any(pinv != 0, axis=1)
    return np.where(dead, -np.inf, lower), np.where(dead, np.inf, upper)


def reallocated_step_function(
    name: str,
    model: ControllerModel,
    phase: PhaseSpec,
    problem: StepProblem,
    allocation_pinv: np.ndarray,
    thrust_lower_N: np.ndarray,
    thrust_upper_N: np.ndarray,
    formulation: Formulation = Formulation.CONDENSED_QP,
) -> tuple[ca.Function, StepProblem]:
    """`build_step_function` for a new allocation (a failed or derated thruster): the
    same phase with its thrust rows held to allocation_pinv @ u in [lower, upper] [N]
    (`check_allocation`; a failed unit's rows as `qp_thrust_limits` says), the cost's
    weights kept as `problem` resolved them (normalised by the nominal authority, as the C
    runtime's generated code keeps them: only the constraints change)."""
    pinv, lower, upper = check_allocation(
        allocation_pinv, thrust_lower_N, thrust_upper_N, problem.allocation_pinv.shape
    )
    lower, upper = qp_thrust_limits(pinv, lower, upper)
    problem = dataclasses.replace(
        problem, allocation_pinv=pinv, thrust_lower_N=lower, thrust_upper_N=upper,
        qp_parts=None, kernels=None,
    )  # fmt: skip
    return _formulated(name, model, phase, problem, Formulation(formulation))


def _formulated(name, model, phase: PhaseSpec, problem: StepProblem, formulation: Formulation):
    if formulation is Formulation.CONDENSED_QP:
        fn, parts, kernels = _condensed_formulation(name, model, phase, problem)
        return fn, dataclasses.replace(problem, qp_parts=parts, kernels=kernels)
    build = {
        Formulation.IPOPT_REFERENCE: _reference_formulation,
        Formulation.NMPC: _nonlinear_formulation,
    }[formulation]
    return build(name, model, phase, problem), problem


def _input_shapes(model: ControllerModel, phase: PhaseSpec) -> dict[str, tuple[int, int]]:
    n, m, horizon, moves = model.n_states, model.n_inputs, phase.horizon, phase.moves
    return {
        "x": (n, 1), "x_prev": (n, 1), "u_start": (m, 1), "u_end": (m, 1),
        "ref": (model.n_outputs, horizon), "depth_limit": (1, horizon), "psi_ms": (1, 1),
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
    if phase.discretisation is Method.SERIES:
        a_cont, b_cont = model.a_matrix(inputs.x, inputs.current), model.b_matrix(inputs.x)
        disc = discretise(a_cont, b_cont, phase.dt, phase.hold, phase.discretisation)
    else:  # the split exponential's SX code, called on the step's symbols
        a, b0, b1 = discrete_model(model, phase)(inputs.x, inputs.current)
        disc = DiscreteModel(a, b0, b1, phase.hold, phase.dt)
    last = prediction.last_interval_inputs(inputs.u_start, inputs.u_end, phase.hold)
    raw = prediction.one_step_residual(disc.A, disc.B0, disc.B1, inputs.x, inputs.x_prev, *last)
    return _Symbols(inputs, disc, prediction.filtered_residual(raw, inputs.d_prev, inputs.d_gain))


def _condensed_formulation(name, model, phase: PhaseSpec, problem: StepProblem):
    """The condensed QP (`formulation.condensing`): qp_data, the phase's conic solver
    behind the ill-posed-data switch, and post, composed into one MX Function."""
    inp = StepInputs(**{k: ca.MX.sym(k, *s) for k, s in _input_shapes(model, phase).items()})
    parts = build_qp_parts(name, model, phase, problem, inp)
    data = dict(zip(QP_OUTPUTS, parts.qp_data(*inp.values()), strict=True))
    n_z, n_rows = parts.n_z, parts.n_rows
    qp = ca.conic(
        f"{name}_conic",
        phase.solver.value,
        {"h": ca.Sparsity.diag(n_z), "a": ca.Sparsity.dense(n_rows, n_z)},
        _solver_options(phase),
    )
    lower, upper = data["lower"], data["upper"]
    x0 = ca.DM.zeros(n_z)  # DAQP ignores the initial point
    y = _skippable(qp)(
        data["skip"], ca.DM.eye(n_z), data["f"], data["m_t"].T, lower[n_z:], upper[n_z:],
        lower[:n_z], upper[:n_z], x0, ca.DM.zeros(n_z), ca.DM.zeros(n_rows), ca.DM(), ca.DM(),
    )[0]  # fmt: skip
    extra = [y] + [data[k] for k in POST_EXTRA_INPUTS[1:]]
    outputs = StepOutputs(*parts.post(*inp.values(), *extra))
    kernels = build_compact_kernels(name, model, phase, problem, inp)
    return step_function(name, inp, outputs), parts, kernels


def _skippable(qp: ca.Function) -> ca.Function:
    """The QP behind a switch on a first input `skip`: nonzero returns zeros without calling
    the solver. Only the chosen branch runs, in the VM and in the generated C alike."""
    inputs = [ca.SX.sym(qp.name_in(i), qp.sparsity_in(i)) for i in range(qp.n_in())]
    zeros = [ca.SX.zeros(qp.sparsity_out(i)) for i in range(qp.n_out())]  # written to res
    skipped = ca.Function(f"{qp.name()}_skipped", inputs, zeros, qp.name_in(), qp.name_out())
    return ca.Function.if_else(f"{qp.name()}_guarded", skipped, qp)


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


def _interval_model(model, phase: PhaseSpec, sym: _Symbols, offset, nonlinear: bool) -> Callable:
    """(x, u0, u1) -> the state one interval later, plus the offset d: RK4 on the
    nonlinear model, or the model discretised at p = x (`prediction.one_step`)."""
    if nonlinear:
        current = sym.inputs.current
        return lambda x, u0, u1: _rk4_step(model, x, u0, u1, phase.dt, current) + offset
    disc = sym.disc
    return lambda x, u0, u1: prediction.one_step(disc.A, disc.B0, disc.B1, x, u0, u1, offset)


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
        last = prediction.last_interval_inputs(inp.u_start, inp.u_end, phase.hold)
        raw = inp.x - _rk4_step(model, inp.x_prev, *last, phase.dt, inp.current)
        offset = prediction.filtered_residual(raw, inp.d_prev, inp.d_gain)
        tolerances = {"tol": 1e-6, "acceptable_tol": 1e-4, "max_iter": 100}
    else:
        tolerances = {"tol": 1e-12, "acceptable_tol": 1e-12, "max_iter": 500}
    step = _interval_model(model, phase, sym, offset, nonlinear)
    x_pred = prediction.rollout(
        step, inp.x, prediction.input_samples(inp.u_end, du), horizon, phase.hold
    )
    y_pred = prediction.outputs(model.output_matrix, x_pred)
    err = y_pred - inp.ref
    cost = ca.sum2(ca.sum1(ca.DM(problem.weights.outputs) * err**2))
    cost += ca.sum2(ca.sum1(ca.DM(problem.weights.moves) * du**2))
    if families:
        cost += phase.slack_weight * ca.sumsqr(slack) + phase.slack_linear_weight * ca.sum1(slack)
    opti.minimize(cost)
    rows = []
    if phase.constraints.thrust:
        thrust_n = prediction.thrust(problem.allocation_pinv, prediction.plan(inp.u_end, du))
        bounds = prediction.thrust_bounds(problem.thrust_lower_N, problem.thrust_upper_N, moves)
        lower, upper = (ca.DM(b) for b in bounds)
        opti.subject_to(opti.bounded(lower, thrust_n, upper))
        rows.append(prediction.thrust_violation(thrust_n, lower, upper))
    steps = constrained_steps(phase)
    for i, fam in enumerate(families):
        context = RowContext(
            model.control.outputs,
            phase.constraints,
            inp.psi_ms,
            inp.ref[:, steps],
            inp.depth_limit[:, steps],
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
    guarded = inf_unless_finite(result.residual, outer, result.values())
    return step_function(name, outer, dataclasses.replace(result, residual=guarded))
