"""The condensed QP of one phase as two CasADi Functions shaped for a small CPU.

`qp_data` maps the step inputs to the QP in DAQP's least-distance form plus what `post`
needs; `post` maps the QP's solution back to the step's outputs and checks it. Between
them sits the QP solver: CasADi's `conic` in-process, DAQP called directly on
caller-owned memory in the generated C (`codegen/templates/step.c.in`).

Why two functions and scalar kernels. Written as dense MX matrix algebra, the condensing
left every temporary of the horizon alive at once (0.5 MB of work memory per phase) and
spent most of its time in generic matrix-product loops. Here each prediction step is one
call of a scalar (SX) kernel that exploits the model's structural zeros, chained over the
horizon in an MX graph: the work memory is the kernel's carry, the stacked outputs and
the constraint rows, and the code is one loop body per kernel.

Math (docs/paper.md §6). With G_l = C A^l, S_j = sum_{l<j} G_l,
Q_s = sum_{l<s} G_l B0, Q'_s = sum_{l<s} G_l B1, the output at step j = 1..Np is
    y_j = G_j x + S_j drive + sum_k R_{j-k} dU_k,  drive = d + (B0 + B1) u_end,
with R_s = Q_s (ZOH) or Q_{s-1} + Q'_s (FOH), R_{<=0} = 0. The kernel at step j carries
(G_{j-1}, Q_{j-1}, Q'_{j-1}), the free response's state x_{j-1} (x_j = A x_{j-1} + drive,
so G_j x + S_j drive = C x_j), the last Nc - 1 blocks R, and accumulates
    F_d += R_j' W R_{j-d}  (d < Nc),   grad_k += R_{j-k}' W (y_j^free - ref_j),
so H_{k,k+d} = F_d after step Np - k (Theta' W Theta without forming Theta) and the
gradient is 2 grad. At constrained steps it also emits the soft-constraint rows.

The gains R_s come one of two ways, the cheaper for the phase's model
(`prediction.propagates_inputs`): from the output rows G (p x n, above), or from the
input response V_s = sum_{l<s} A^l B1 + sum_{l<s-1} A^l B0 (FOH; sum_{l<s} A^l B0 for
ZOH), carried as V_{s+1} = A V_s + B_sum from V_1 = B_first, with R_s = C V_s. V keeps
the structural zeros of B where each input drives only its own lag states
(`prediction.input_response_pattern`), so a step costs A's entries in V's columns
instead of p (nnz A + nnz B0 + nnz B1): a third for the BlueROV2 Heavy (24 states, 6
outputs), half for the paper vehicle.

The LDP form. With H = R'R (Cholesky) and y = R z, min 1/2 z'Hz + f'z s.t. A z in bounds
is min 1/2 |y|^2 + (R^-T f)'y s.t. A R^-1 y in bounds: what DAQP solves internally. Doing
the transform here, with R^-1 upper triangular, costs n(n+1)/2 products per row in a
straight-line kernel instead of DAQP's generic loop (a third of the step's time before);
DAQP is then handed H = I (in-process) or no Hessian (the C step), which it treats
exactly, and the slacks' bounds z_s >= 0 become rows of R^-1.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from uuv_casadi.discretisation.hold import Hold, Method, discretise
from uuv_casadi.discretisation.split_exponential import norm_bound, split_exact, split_states
from uuv_casadi.formulation import prediction
from uuv_casadi.formulation.phase import PhaseSpec
from uuv_casadi.formulation.signature import STEP_OUTPUTS, StepOutputs
from uuv_casadi.formulation.soft_constraints import RowContext, SoftFamily, soft_rows

#: QP data beyond this magnitude is not a physical problem (an overflow on the way) [-].
QP_DATA_LIMIT = 1e100
_LARGEST_FLOAT = float(np.finfo(float).max)

#: qp_data's outputs: DAQP's problem, then what post needs.
QP_OUTPUTS = ("m_t", "f", "lower", "upper", "skip", "rinv", "offset")
#: post's extra inputs, after the step inputs.
POST_EXTRA_INPUTS = ("y", "skip", "rinv", "offset")


@dataclass(frozen=True)
class QpParts:
    """The two halves of a condensed step and the QP's dimensions.

    qp_data: step inputs -> QP_OUTPUTS, the QP in DAQP's LDP form min 1/2 |y|^2 + f'y
    s.t. lower <= [y; M y] <= upper, with z = rinv y: m_t (n_z x n_rows: M transposed, i.e.
    M row-major), f (n_z), lower/upper (n_z + n_rows), skip (1 if the data are not a sane
    QP: do not solve), rinv (n_z x n_z, upper triangular), offset (n: the output d).
    post: step inputs + POST_EXTRA_INPUTS -> step outputs.
    """

    qp_data: ca.Function
    post: ca.Function
    n_z: int
    n_rows: int


def constrained_steps(phase: PhaseSpec) -> list[int]:
    """Horizon indices (0-based) where output constraints are imposed: every
    `constraint_stride`-th step, always including the last one."""
    stride = phase.constraint_stride
    return list(range(phase.horizon - 1, -1, -stride))[::-1]


def discrete_model(model, phase: PhaseSpec) -> ca.Function:
    """(x, current) -> (A, B0, B1) of the phase's hold and discretisation at p = x, as SX
    scalar code on the model's structural non-zeros: the truncated series, or the split
    exponential (`discretisation.split_exponential`: the thruster lag's part computed
    here, once; SX kernels looped for the rigid body, the squarings fixed by the model's
    bound over the scheduling range)."""
    n = model.n_states
    x, current = ca.SX.sym("x", n), ca.SX.sym("current", 3)
    a, b = model.a_matrix(x, current), model.b_matrix(x)
    if phase.discretisation is Method.SERIES:
        disc = discretise(a, b, phase.dt, phase.hold, phase.discretisation)
        return ca.Function("discrete_model", [x, current], [disc.A, disc.B0, disc.B1])
    body = split_states(a, b, ca.vertcat(x, current)).body
    bound = norm_bound(model.a_matrix, model.layout.names, body)
    exact = split_exact(a, b, [x, current], phase.dt, phase.hold, bound)
    x_mx, current_mx = ca.MX.sym("x", n), ca.MX.sym("current", 3)
    return ca.Function("discrete_model", [x_mx, current_mx], exact(x_mx, current_mx))


def _stage_kernel(
    model,
    phase: PhaseSpec,
    output_weights: tuple[float, ...],
    families,
    sparsity,
    constrained: bool,
    name: str,
    drive_pattern: ca.Sparsity | None = None,
) -> ca.Function:
    """One prediction step of the condensing (see the module docstring), in SX. Its carry
    is (G, x_free, Q, Q', window, hsum, grad), or with `drive_pattern` (V's pattern:
    `prediction.propagates_inputs`) (V, x_free, window, hsum, grad) and one more input,
    this step's input drive (B_first at the first step, B_sum after: `prologue_function`)."""
    inputs_form = drive_pattern is not None
    n, m, p, moves = model.n_states, model.n_inputs, model.n_outputs, phase.moves
    foh = phase.hold is Hold.FOH
    a, b0, b1 = (ca.SX.sym(k, sp) for k, sp in zip(("A", "B0", "B1"), sparsity, strict=True))
    drive, ref = ca.SX.sym("drive", n), ca.SX.sym("ref", p)
    psi_ms, depth_limit = ca.SX.sym("psi_ms"), ca.SX.sym("depth_limit")
    x_free = ca.SX.sym("x_free", n)
    window = ca.SX.sym("window", p, m * (moves - 1))
    hsum = ca.SX.sym("hsum", m, m * moves)
    grad = ca.SX.sym("grad", m, moves)
    w = ca.diag(ca.DM(output_weights))
    output_matrix = ca.DM(model.output_matrix)

    x_free_new = a @ x_free + drive  # G_j x + S_j drive = C x_free_j
    free = output_matrix @ x_free_new
    if inputs_form:
        v, v_drive = input_response_symbols(drive_pattern)
        v_new, gain = input_response_step(model, a, v, v_drive)  # V_{j+1}, R_{j+1}
        head, carried = [v, x_free], [v_new, x_free_new]
        extra = [v_drive]
    else:
        g = ca.SX.sym("g", p, n)
        q0, q1 = ca.SX.sym("q0", p, m), ca.SX.sym("q1", p, m if foh else 0)
        q0_new = q0 + g @ b0
        q1_new = q1 + g @ b1 if foh else q1
        gain = q0 + q1_new if foh else q0_new
        head, carried = [g, x_free, q0, q1], [g @ a, x_free_new, q0_new, q1_new]
        extra = []
    theta = ca.horzcat(gain, window)  # [R_j, R_{j-1}, ..., R_{j-Nc+1}]
    blocks = [theta[:, k * m : (k + 1) * m] for k in range(moves)]
    weighted = w @ gain
    same_lag = ca.tril2symm(ca.tril(weighted.T @ gain))  # symmetric: half the products
    lags = [same_lag] + [weighted.T @ blocks[d] for d in range(1, moves)]
    hsum_new = hsum + ca.horzcat(*lags)
    err = w @ (free - ref)
    grad_new = grad + ca.horzcat(*[blocks[k].T @ err for k in range(moves)])
    window_new = theta[:, : m * (moves - 1)]

    inputs = [*head, window, hsum, grad, a, b0, b1, drive, *extra, ref, psi_ms, depth_limit]
    outputs = [*carried, window_new, hsum_new, grad_new]
    outputs = [ca.densify(o) for o in outputs]
    if constrained:
        outputs += soft_row_block(model, phase, families, theta, free, psi_ms, ref, depth_limit)
    return ca.Function(name, inputs, outputs)


def soft_row_block(model, phase: PhaseSpec, families, theta, free, psi_ms, ref, depth_limit):
    """[columns, upper] of one constrained step's soft-constraint rows: the rows of A as
    columns (n_du + n_soft x rows: the moves' part from theta = [R_j, ..., R_{j-Nc+1}], -1
    at the row's slack) and their upper bounds (rows), from the free response `free`."""
    n_du, n_soft = model.n_inputs * phase.moves, len(families)
    linear_ctx = RowContext(model.control.outputs, phase.constraints, psi_ms)
    affine_ctx = RowContext(model.control.outputs, phase.constraints, psi_ms, ref, depth_limit)
    columns, upper = [], []
    for i, fam in enumerate(families):
        indicator = ca.DM.zeros(n_soft, 1)
        indicator[i] = -1
        for lin, base in zip(
            soft_rows(fam, theta, linear_ctx), soft_rows(fam, free, affine_ctx), strict=True
        ):
            columns.append(ca.vertcat(lin.T, indicator))
            upper.append(-base)
    assert ca.horzcat(*columns).shape[0] == n_du + n_soft
    return [ca.densify(ca.horzcat(*columns)), ca.densify(ca.vertcat(*upper))]


def _rows_per_step(model, families: tuple[SoftFamily, ...], phase: PhaseSpec) -> int:
    y = ca.SX.sym("y", model.n_outputs, 1)
    ctx = RowContext(model.control.outputs, phase.constraints, ca.SX.sym("psi"))
    return sum(len(soft_rows(f, y, ctx)) for f in families)


#: The prologue's outputs; `PROLOGUE_INPUT_DRIVES` follow when the condensing carries the
#: input response (`prediction.propagates_inputs`).
PROLOGUE_OUTPUTS = ("a", "b0", "b1", "offset", "drive")
PROLOGUE_INPUT_DRIVES = ("v_first", "v_drive")


def prologue_function(model, phase: PhaseSpec, name: str = "prologue") -> ca.Function:
    """(x, x_prev, u_start, u_end, d_prev, d_gain, current) -> (A, B0, B1, offset, drive):
    the model discretised at p = x, the filtered one-step residual d and the free
    response's constant drive d + (B0 + B1) u_end (module docstring); where the
    condensing carries the input response (`carries_inputs`), then B_first and B_sum
    (`prediction.propagates_inputs`) on V's pattern (`prediction.input_response_pattern`)."""
    n, m = model.n_states, model.n_inputs
    series = phase.discretisation.value == "series"
    sym = ca.SX.sym if series else ca.MX.sym
    x, x_prev, d_prev, current = sym("x", n), sym("x_prev", n), sym("d_prev", n), sym("c", 3)
    u_start, u_end, d_gain = sym("u_start", m), sym("u_end", m), sym("d_gain")
    a, b0, b1 = discrete_model(model, phase)(x, current)
    last = prediction.last_interval_inputs(u_start, u_end, phase.hold)
    raw = prediction.one_step_residual(a, b0, b1, x, x_prev, *last)
    offset = prediction.filtered_residual(raw, d_prev, d_gain)
    drive = offset + (b0 + b1) @ u_end
    outputs = [a, b0, b1, ca.densify(offset), ca.densify(drive)]
    sparsity = (a.sparsity(), b0.sparsity(), b1.sparsity())
    if prediction.propagates_inputs(*sparsity, model.n_outputs):
        foh = phase.hold is Hold.FOH
        first, total = (b1, b0 + b1) if foh else (b0, b0)
        pattern = prediction.input_response_pattern(
            sparsity[0], [first.sparsity(), total.sparsity()]
        )
        outputs += [ca.project(first, pattern), ca.project(total, pattern)]
    return ca.Function(name, [x, x_prev, u_start, u_end, d_prev, d_gain, current], outputs)


def input_response_symbols(pattern: ca.Sparsity) -> tuple[ca.SX, ca.SX]:
    """V and its drive as SX symbols on V's pattern (`prediction.input_response_pattern`)."""
    return ca.SX.sym("v", pattern), ca.SX.sym("v_drive", pattern)


def input_response_step(model, a, v, v_drive) -> tuple[ca.SX, ca.SX]:
    """(V_{j+1} = A V_j + drive on V's stored entries, R_{j+1} = C V_{j+1} dense p x m):
    one step of the input response, A's and V's structural zeros skipped."""
    v_new = ca.project(a @ v + v_drive, v.sparsity())
    return v_new, ca.densify(ca.DM(model.output_matrix) @ v_new)


def input_drive_pattern(prologue: ca.Function) -> ca.Sparsity | None:
    """V's pattern where the phase's condensing carries the input response (its prologue
    gives the input drives, `prologue_function`), else None."""
    return prologue.sparsity_out(len(PROLOGUE_OUTPUTS)) if carries_inputs(prologue) else None


def carries_inputs(prologue: ca.Function) -> bool:
    """Whether a phase's condensing carries the input response V (its prologue gives the
    input drives, `prologue_function`) rather than the output rows G."""
    return prologue.n_out() == len(PROLOGUE_OUTPUTS) + len(PROLOGUE_INPUT_DRIVES)


def _upper_inverse(r: ca.SX) -> ca.SX:
    """The inverse of an upper-triangular SX matrix by back substitution (n^3/6 products,
    where a general symbolic inverse would expand the whole matrix)."""
    n = r.shape[0]
    x = ca.SX(n, n)
    for j in range(n):
        x[j, j] = 1 / r[j, j]
        for i in range(j - 1, -1, -1):
            x[i, j] = -ca.dot(r[i, i + 1 : j + 1].T, x[i + 1 : j + 1, j]) / r[i, i]
    return x


def _finish(model, phase: PhaseSpec, problem, n_upper: int) -> ca.Function:
    """(F snapshots, grad, u_end, du_guess, constraint uppers) -> (f, lower, upper, skip,
    rinv, slack_rows), in SX: the QP min 1/2 z'Hz + f'z in the LDP variable y = R z
    (H = R'R, module docstring), DAQP's bounds [y; rows] and the ill-posed flag."""
    m, moves, n_soft = model.n_inputs, phase.moves, len(problem.soft_families)
    n_du = m * moves
    snapshots = [ca.SX.sym(f"F{k}", m, m * moves) for k in range(moves)]
    grad, u_end = ca.SX.sym("grad", m, moves), ca.SX.sym("u_end", m)
    du_guess, uppers = ca.SX.sym("du_guess", m, moves), ca.SX.sym("uppers", n_upper)
    block = [[None] * moves for _ in range(moves)]
    for k in range(moves):
        for d in range(moves - k):
            f_d = snapshots[k][:, d * m : (d + 1) * m]
            block[k][k + d] = f_d
            block[k + d][k] = f_d.T
    hess = 2 * ca.vertcat(*[ca.horzcat(*row) for row in block])
    hess = hess + ca.diag(ca.DM(2 * problem.weights.move_diagonal(moves)))
    h = ca.diagcat(hess, 2 * phase.slack_weight * ca.DM.eye(n_soft))
    f = ca.vertcat(2 * ca.vec(grad), phase.slack_linear_weight * ca.DM.ones(n_soft))
    rinv = _upper_inverse(ca.chol(h))
    f_ldp = rinv.T @ f
    n_z = n_du + n_soft
    lower = [-ca.inf * ca.DM.ones(n_z)]
    upper = [ca.inf * ca.DM.ones(n_z)]
    if phase.constraints.thrust:  # the rows' constant part: the thrust of dU = 0
        held = prediction.thrust(problem.allocation_pinv, prediction.plan(u_end, ca.SX(m, moves)))
        low, high = prediction.thrust_bounds(problem.thrust_lower_N, problem.thrust_upper_N, moves)
        lower.append(ca.DM(low) - held)
        upper.append(ca.DM(high) - held)
    lower += [-ca.inf * ca.DM.ones(n_upper), ca.DM.zeros(n_soft)]
    upper += [uppers, ca.inf * ca.DM.ones(n_soft)]
    lower, upper = ca.vertcat(*lower), ca.vertcat(*upper)
    # Never hand the solver NaN, inf, absurd magnitudes or crossed bounds: such a step skips
    # the QP (y = 0) and its residual is +inf. Every entry of the prediction reaches a
    # diagonal entry of H (a sum of squares), so diag(H), f, the factor's diagonal, the
    # bounds and the warm start cover all of the QP's data at a fraction of checking A.
    data = ca.vertcat(ca.diag(h), f, ca.diag(rinv), f_ldp, ca.vec(du_guess))
    skip = ca.logic_or(_any_beyond(data, QP_DATA_LIMIT), _any_crossed(lower, upper))
    slack_rows = rinv[n_du:, :].T  # z_slack = rinv[n_du:, :] y >= 0
    outputs = [ca.densify(v) for v in (f_ldp, lower, upper, skip, rinv, slack_rows)]
    return ca.Function("finish", [*snapshots, grad, u_end, du_guess, uppers], outputs)


def _ldp_rows(n_z: int, rows: int | ca.DM) -> ca.Function:
    """(rows of A as columns, rinv) -> the same rows of M = A rinv, as columns (rinv upper
    triangular: n(n+1)/2 products a row). A constant block (the thrust rows) is built in,
    so its structural zeros cost nothing."""
    rinv = ca.SX.sym("rinv", ca.Sparsity.upper(n_z))
    if isinstance(rows, ca.DM):
        return ca.Function("ldp_const_rows", [rinv], [ca.densify(rinv.T @ ca.sparsify(rows))])
    a = ca.SX.sym("a", n_z, rows)
    return ca.Function(f"ldp_rows{rows}", [a, rinv], [ca.densify(rinv.T @ a)])


def _thrust_rows(model, phase: PhaseSpec, problem, pinv: ca.SX | None = None):
    """The thrust rows of A transposed (n_z x thrusters*Nc): `prediction.thrust` is affine
    in dU, so its Jacobian in vec(dU) is the constant row block (the held part goes into
    the bounds, `_finish`). With `pinv` (an SX symbol) the block is its entries placed
    (SX, exact copies: the allocation as a runtime parameter), else a DM of the problem's."""
    m, moves = model.n_inputs, phase.moves
    u_end, du = ca.SX.sym("u_end", m), ca.SX.sym("du", m, moves)
    allocation = problem.allocation_pinv if pinv is None else pinv
    planned = prediction.thrust(allocation, prediction.plan(u_end, du))
    rows = ca.jacobian(planned, ca.vec(du))
    if pinv is None:
        rows = ca.evalf(rows)
        return ca.vertcat(rows.T, ca.DM(len(problem.soft_families), rows.shape[0]))
    return ca.vertcat(rows.T, ca.SX(len(problem.soft_families), rows.shape[0]))


def build_qp_parts(name: str, model, phase: PhaseSpec, problem, inputs) -> QpParts:
    """The phase's `qp_data` and `post` Functions (`inputs`: the step's MX symbols)."""
    m, horizon, moves = model.n_inputs, phase.horizon, phase.moves
    families = problem.soft_families
    n_z = m * moves + len(families)
    inp = inputs

    prologue = prologue_function(model, phase)
    drive_pattern = input_drive_pattern(prologue)
    inputs_form = drive_pattern is not None
    a, b0, b1, offset, drive, *input_drives = prologue(
        inp.x, inp.x_prev, inp.u_start, inp.u_end, inp.d_prev, inp.d_gain, inp.current
    )
    sparsity = tuple(prologue.sparsity_out(i) for i in range(3))
    steps = set(constrained_steps(phase))
    kernels = {
        flag: _stage_kernel(
            model,
            phase,
            problem.weights.outputs,
            families,
            sparsity,
            flag,
            f"{name}_stage{int(flag)}",
            drive_pattern,
        )
        for flag in (False, True)
    }
    foh = phase.hold is Hold.FOH
    p = model.n_outputs
    sums = [ca.DM.zeros(p, m * (moves - 1)), ca.DM.zeros(m, m * moves), ca.DM.zeros(m, moves)]
    if inputs_form:
        carry = [ca.DM(drive_pattern, 0.0), inp.x, *sums]
    else:
        carry = [
            ca.DM(model.output_matrix), inp.x, ca.DM.zeros(p, m),
            ca.DM.zeros(p, m if foh else 0), *sums,
        ]  # fmt: skip
    n_carry = len(carry)
    columns, uppers = [], []
    snapshots: dict[int, ca.MX] = {}
    for j in range(horizon):
        constrained = j in steps
        extra = [input_drives[0] if j == 0 else input_drives[1]] if inputs_form else []
        out = kernels[constrained](
            *carry, a, b0, b1, drive, *extra, inp.ref[:, j], inp.psi_ms, inp.depth_limit[:, j]
        )
        carry = list(out[:n_carry])
        if constrained:
            columns.append(out[n_carry])
            uppers.append(out[n_carry + 1])
        if j + 1 >= horizon - moves + 1:
            snapshots[horizon - (j + 1)] = carry[-2]  # F_d after step Np - k, k = Np - (j+1)

    if phase.constraints.thrust:
        columns.insert(0, _thrust_rows(model, phase, problem))
    n_rows = sum(c.shape[1] for c in columns)
    upper_rows = ca.vertcat(*uppers) if uppers else ca.MX(0, 1)
    finish = _finish(model, phase, problem, upper_rows.shape[0])
    f, lower, upper, skip, rinv, slack_rows = finish(
        *[snapshots[k] for k in range(moves)], carry[-1], inp.u_end, inp.du_guess, upper_rows
    )
    upper_rinv = ca.project(rinv, ca.Sparsity.upper(n_z))
    row_kernels: dict[int, ca.Function] = {}
    m_t = []
    for block in columns:
        if isinstance(block, ca.DM):
            m_t.append(_ldp_rows(n_z, block)(upper_rinv))
        else:
            width = block.shape[1]
            kernel = row_kernels.setdefault(width, _ldp_rows(n_z, width))
            m_t.append(kernel(block, upper_rinv))
    m_t = ca.horzcat(*m_t, slack_rows)
    qp_data = ca.Function(
        f"{name}_qp",
        inp.values(),
        [m_t, f, lower, upper, skip, rinv, offset],
        list(inp.as_dict()),
        list(QP_OUTPUTS),
    )
    post = _post_function(name, model, phase, problem, inp, n_z, horizon)
    thrust_rows = problem.allocation_pinv.shape[0] * moves if phase.constraints.thrust else 0
    assert n_rows == thrust_rows + len(steps) * _rows_per_step(model, families, phase)
    return QpParts(qp_data, post, n_z, n_rows + len(families))


def _step_kernel(model, sparsity) -> ca.Function:
    """`prediction.one_step` and its outputs (`prediction.outputs`) in SX, with the model's
    structural zeros."""
    n, m = model.n_states, model.n_inputs
    a, b0, b1 = (ca.SX.sym(k, sp) for k, sp in zip(("A", "B0", "B1"), sparsity, strict=True))
    x, offset = ca.SX.sym("x", n), ca.SX.sym("offset", n)
    u0, u1 = ca.SX.sym("u0", m), ca.SX.sym("u1", m)
    x_next = prediction.one_step(a, b0, b1, x, u0, u1, offset)
    y_next = prediction.outputs(model.output_matrix, x_next)
    return ca.Function(
        "rollout", [x, u0, u1, a, b0, b1, offset], [ca.densify(x_next), ca.densify(y_next)]
    )


def _post_function(name, model, phase, problem, inp, n_z: int, horizon: int) -> ca.Function:
    """(step inputs, y, skip, rinv, offset) -> step outputs, z = rinv y (`post_graph`)."""
    y_ldp, rinv = ca.MX.sym("y", n_z), ca.MX.sym("rinv", n_z, n_z)
    skip, offset = ca.MX.sym("skip"), ca.MX.sym("offset", model.n_states)
    z = ca.project(rinv, ca.Sparsity.upper(n_z)) @ y_ldp
    disc = discrete_model(model, phase)
    outputs = post_graph(model, phase, problem, inp, z, skip, offset, disc(inp.x, inp.current))
    return ca.Function(
        f"{name}_post",
        [*inp.values(), y_ldp, skip, rinv, offset],
        outputs.values(),
        [*inp.as_dict(), *POST_EXTRA_INPUTS],
        list(STEP_OUTPUTS),
    )


def post_graph(
    model, phase, problem, inp, z, skip, offset, discrete, allocation=None
) -> StepOutputs:
    """The step's outputs from the QP's solution z = (vec dU, slack), the skip flag, the
    output d (`offset`) and the discrete model (A, B0, B1) at the step's inputs `inp`. The
    prediction is recomputed by the one-step recursion (`prediction.rollout`), not from the
    condensed matrices, so the residual (the largest violation of the returned point) also
    checks the condensing. `allocation`: (pinv, lower, upper) as symbols (the compact
    step's runtime allocation), else the problem's constants."""
    m, moves, horizon = model.n_inputs, phase.moves, phase.horizon
    n_du = m * moves
    families = problem.soft_families
    du = ca.reshape(z[:n_du], m, moves)
    slack = z[n_du:]

    a, b0, b1 = discrete
    kernel = _step_kernel(model, tuple(v.sparsity() for v in discrete))
    y_pred = prediction.rollout(
        lambda x, u0, u1: tuple(kernel(x, u0, u1, a, b0, b1, offset)),
        inp.x,
        prediction.input_samples(inp.u_end, du),
        horizon,
        phase.hold,
    )

    rows = [-slack]
    if phase.constraints.thrust:
        pinv, lower, upper = allocation or (
            problem.allocation_pinv,
            problem.thrust_lower_N,
            problem.thrust_upper_N,
        )
        thrust_n = prediction.thrust(pinv, prediction.plan(inp.u_end, du))
        bounds = prediction.thrust_bounds(lower, upper, moves)
        rows.append(prediction.thrust_violation(thrust_n, *bounds))
    steps = constrained_steps(phase)
    context = RowContext(
        model.control.outputs,
        phase.constraints,
        inp.psi_ms,
        inp.ref[:, steps],
        inp.depth_limit[:, steps],
    )
    for i, fam in enumerate(families):
        rows += [ca.vec(g) - slack[i] for g in soft_rows(fam, y_pred[:, steps], context)]
    residual = ca.fmax(ca.mmax(ca.vertcat(*rows, ca.DM(-1.0))), 0)
    residual = ca.if_else(skip, ca.inf, residual)
    residual = inf_unless_finite(residual, inp, [z, offset])  # y_pred: from these
    return StepOutputs(du, y_pred, slack, residual, offset)


def inf_unless_finite(residual: ca.MX, inp, outputs: list) -> ca.MX:
    """The residual, or +inf if any input (`StepInputs`) or output is NaN or infinite: a
    NaN bound would otherwise drop its constraint silently, and a NaN answer pass the
    residual check (IEEE max ignores NaN). In the graph, so every backend, generated C
    included, agrees; shared by every formulation."""
    values = ca.vertcat(*[ca.vec(v) for v in inp.values()], *[ca.vec(o) for o in outputs])
    nonfinite = ca.mmax(ca.if_else(ca.fabs(values) <= _LARGEST_FLOAT, 0, 1))
    return ca.if_else(nonfinite > 0, ca.inf, residual)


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
