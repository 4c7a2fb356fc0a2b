"""The condensed QP's per-step kernels for the compact C step: small SX Functions that the
generated C (``codegen/templates/qp_data.c.in``) calls in loops over the horizon.

`condensing.build_qp_parts` chains one big kernel per prediction step in an MX graph; its C
is straight-line code of ~270 KB a phase, far beyond an instruction cache or a small
microcontroller's flash. The same arithmetic is cut here into kernels of a few KB each,
every entry computed by the same sums in the same order, so the C step's QP is the
in-process one to the last bit:

- `input_response`: V <- A V + drive on V's pattern and R_j = C V (once a step), where
  the phase carries the input response (`condensing`'s docstring); else `output_row`:
  one output row of the carried (G, Q, Q') times the phase's (A, B0, B1) and the row's
  R_j (called p times a step: row i of G A only needs row i of G);
- `free_response`: x_free <- A x_free + drive and its outputs C x_free;
- `same_lag`, `lag`, `gradient`: the Hessian's and gradient's sums F_0 += R_j' W R_j
  (and W R_j, which `lag` takes), F_d += R_j' W R_{j-d} (called for d = 1..Nc-1),
  grad_k += R_{j-k}' W e_j (k = 0..Nc-1; neither is called while R_{j-k} is still 0);
- `soft_rows`: a constrained step's rows of A and their upper bounds;
- `ldp_row`: one row of M = A R^-1 (called once per row);
- the thrust rows of A from the allocation pinv are copies, made by the C
  (``thrust_rows``, `check_thrust_placement`); `thrust_bounds`: their bounds less the held
  thrust; `constants`: the initial G (= C), the Hessian's constant
  diagonal and f's slack part;
- `post`: `condensing.post_graph` on z = R^-1 y and the prologue's (A, B0, B1).

The allocation (pinv, per-thruster lower and upper limits) is a runtime parameter of
the thrust rows, `thrust_bounds` and `post`, not a constant of their code: the C step reads
it from its work array, where `<symbol>_allocate` writes a new one (a thruster failed,
docs/c-runtime.md) and the step writes the nominal one before its first solve. Its
entries are copied or multiplied as the constants were, so the nominal QP is the same.

Blocks of R are passed as `input_response` writes them (p x m) or, with `output_row`,
transposed (m x p: row i of R_j is contiguous), so it writes R_j's row i where the sums
and `soft_rows` read it. The C between them holds the
carries in alternating buffers, factors H = R'R (LDL', as CasADi's `chol`) and inverts R.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.formulation import prediction
from uuv_casadi.formulation.condensing import (
    _thrust_rows,
    constrained_steps,
    input_drive_pattern,
    input_response_step,
    input_response_symbols,
    post_graph,
    prologue_function,
    soft_row_block,
)
from uuv_casadi.formulation.phase import PhaseSpec
from uuv_casadi.formulation.signature import STEP_OUTPUTS

#: The compact post's inputs after the step's own: the QP's solution z = R^-1 y, the skip
#: flag, the output d and the prologue's (A, B0, B1), which post would otherwise recompute.
#: Then the allocation: pinv (thrusters x m), lower and upper limits (thrusters) [N].
POST_INPUTS = ("z", "skip", "offset", "a", "b0", "b1", "pinv", "thrust_lower", "thrust_upper")


@dataclass(frozen=True)
class CompactKernels:
    """A phase's kernels (module docstring) and the sizes the C loop needs: n states, m
    inputs, p outputs, Nc moves, Np steps, every `stride`-th step constrained (the last
    included), `rows_per_step` soft rows at each, `n_thrust` thrust rows, `n_soft` slacks.
    `functions`: the kernels to generate."""

    prologue: ca.Function
    output_row: ca.Function | None
    input_response: ca.Function | None
    free_response: ca.Function
    same_lag: ca.Function
    lag: ca.Function
    gradient: ca.Function
    soft_rows: ca.Function | None
    ldp_row: ca.Function
    thrust_rows: ca.Function | None
    thrust_bounds: ca.Function | None
    constants: ca.Function
    post: ca.Function
    n: int
    m: int
    p: int
    moves: int
    horizon: int
    stride: int
    rows_per_step: int
    n_thrust: int
    n_soft: int
    foh: bool
    n_thrusters: int
    inputs_form: bool

    @property
    def functions(self) -> list[ca.Function]:
        fs = [self.prologue, self.output_row, self.input_response, self.free_response]
        fs += [self.same_lag, self.lag]
        fs += [self.gradient, self.soft_rows]
        fs += [self.ldp_row, self.thrust_rows, self.thrust_bounds, self.constants, self.post]
        return [f for f in fs if f is not None]

    @property
    def n_z(self) -> int:
        return self.m * self.moves + self.n_soft

    @property
    def nnz_input_response(self) -> int:
        """Stored entries of the input response V (0 where the condensing carries G)."""
        return int(self.input_response.nnz_in(0)) if self.input_response is not None else 0

    def nnz_discrete(self) -> tuple[int, int, int]:
        """Stored entries of A, B0, B1 (the prologue's sparse outputs)."""
        return tuple(int(self.prologue.nnz_out(i)) for i in range(3))


def check_thrust_placement(rows: ca.SX, pinv: ca.SX, moves: int) -> None:
    """That the thrust rows of A (`condensing._thrust_rows` on the symbol `pinv`, n_z x
    thrusters*Nc) are what ``qp_data.c.in``'s ``thrust_rows`` writes from the allocation:
    row k * thrusters + t holds pinv[t, u] at column i * m + u for every move i <= k, and
    zeros elsewhere (the slacks' columns too): the C copies the Jacobian of
    `prediction.thrust`, not another rule. AssertionError otherwise."""
    n_thrusters, m = pinv.shape
    for r in range(rows.shape[1]):
        k, t = divmod(r, n_thrusters)
        for c in range(rows.shape[0]):
            i, u = divmod(c, m)
            expected = pinv[t, u] if c < m * moves and i <= k else ca.SX(0)
            assert ca.is_equal(rows[c, r], expected), (r, c, rows[c, r], expected)


def build_compact_kernels(name: str, model, phase: PhaseSpec, problem, inp) -> CompactKernels:
    """The kernels of phase `name` (module docstring), named ``<name>_<kernel>``; `inp`: the
    step's MX symbols (`StepInputs`)."""
    n, m, p, moves = model.n_states, model.n_inputs, model.n_outputs, phase.moves
    families = problem.soft_families
    n_du, n_soft = m * moves, len(families)
    n_z = n_du + n_soft
    foh = phase.hold is Hold.FOH
    prologue = prologue_function(model, phase, f"{name}_prologue")
    sparsity = [prologue.sparsity_out(i) for i in range(3)]
    a, b0, b1 = (ca.SX.sym(k, sp) for k, sp in zip(("A", "B0", "B1"), sparsity, strict=True))

    pattern = input_drive_pattern(prologue)
    inputs_form = pattern is not None
    output_row = input_response = None
    if inputs_form:
        v, v_drive = input_response_symbols(pattern)
        input_response = ca.Function(
            f"{name}_input_response",
            [v, a, v_drive],
            list(input_response_step(model, a, v, v_drive)),
        )
    else:
        g, q0 = ca.SX.sym("g", 1, n), ca.SX.sym("q0", 1, m)
        q1 = ca.SX.sym("q1", 1, m if foh else 0)
        q0_new = q0 + g @ b0
        q1_new = q1 + g @ b1 if foh else q1
        gain = q0 + q1_new if foh else q0_new
        output_row = ca.Function(
            f"{name}_output_row",
            [g, q0, q1, a, b0, b1],
            [ca.densify(v) for v in (g @ a, q0_new, q1_new, gain)],
        )

    x_free, drive = ca.SX.sym("x_free", n), ca.SX.sym("drive", n)
    x_free_new = a @ x_free + drive
    free_response = ca.Function(
        f"{name}_free_response",
        [x_free, a, drive],
        [ca.densify(x_free_new), ca.densify(ca.DM(model.output_matrix) @ x_free_new)],
    )

    if inputs_form:  # R_j as input_response leaves it (p x m)
        blocks_t = [ca.SX.sym(f"r{k}", p, m) for k in range(moves)]
        blocks = blocks_t
    else:  # R_j transposed: output_row writes its rows
        blocks_t = [ca.SX.sym(f"r{k}", m, p) for k in range(moves)]
        blocks = [b.T for b in blocks_t]
    free, ref = ca.SX.sym("free", p), ca.SX.sym("ref", p)
    block_sum, grad = ca.SX.sym("f_d", m, m), ca.SX.sym("grad_k", m)
    w = ca.diag(ca.DM(problem.weights.outputs))
    weighted = w @ blocks[0]
    same_lag = ca.Function(
        f"{name}_same_lag",
        [blocks_t[0], block_sum],
        [ca.densify(block_sum + ca.tril2symm(ca.tril(weighted.T @ blocks[0]))), weighted],
    )
    weighted_in = ca.SX.sym("weighted", p, m)  # same_lag's W R_j, once a step
    lag = ca.Function(
        f"{name}_lag",
        [weighted_in, blocks_t[1], block_sum],
        [ca.densify(block_sum + weighted_in.T @ blocks[1])],
    )
    gradient = ca.Function(
        f"{name}_gradient",
        [blocks_t[0], free, ref, grad],
        [ca.densify(grad + blocks[0].T @ (w @ (free - ref)))],
    )

    psi_ms = ca.SX.sym("psi_ms")
    depth = ca.SX.sym("depth_limit")
    soft = None
    rows_per_step = 0
    if families:
        theta = ca.horzcat(*blocks)
        block = soft_row_block(model, phase, families, theta, free, psi_ms, ref, depth)
        rows_per_step = block[0].shape[1]
        soft = ca.Function(f"{name}_soft_rows", [*blocks_t, free, ref, psi_ms, depth], block)

    rinv = ca.SX.sym("rinv", n_z, n_z)
    row = ca.SX.sym("a", n_z)
    ldp_row = ca.Function(f"{name}_ldp_row", [row, rinv], [ca.densify(ca.triu(rinv).T @ row)])

    thrust_bounds = thrust_rows = None
    n_thrust = 0
    n_thrusters = problem.allocation_pinv.shape[0]
    constant_outputs = [ca.densify(ca.DM(model.output_matrix).T)]
    if phase.constraints.thrust:
        u_end = ca.SX.sym("u_end", m)
        pinv = ca.SX.sym("pinv", n_thrusters, m)
        lower, upper = ca.SX.sym("lower", n_thrusters), ca.SX.sym("upper", n_thrusters)
        held = prediction.thrust(pinv, prediction.plan(u_end, ca.SX(m, moves)))
        low, high = prediction.thrust_bounds(lower, upper, moves)
        thrust_bounds = ca.Function(
            f"{name}_thrust_bounds",
            [u_end, pinv, lower, upper],
            [ca.densify(low - held), ca.densify(high - held)],
        )
        rows = _thrust_rows(model, phase, problem, pinv)
        n_thrust = rows.shape[1]
        check_thrust_placement(rows, pinv, moves)  # what qp_data.c.in's thrust_rows copies
    hess_diag = ca.vertcat(
        ca.DM(2 * problem.weights.move_diagonal(moves)), 2 * phase.slack_weight * ca.DM.ones(n_soft)
    )
    constant_outputs += [
        ca.densify(hess_diag),
        ca.densify(phase.slack_linear_weight * ca.DM.ones(n_soft)),
    ]
    constants = ca.Function(f"{name}_constants", [], constant_outputs)

    z, skip = ca.MX.sym("z", n_z), ca.MX.sym("skip")
    offset = ca.MX.sym("offset", n)
    discrete = [ca.MX.sym(k, sp) for k, sp in zip(("A", "B0", "B1"), sparsity, strict=True)]
    allocation = (
        ca.MX.sym("pinv", n_thrusters, m),
        ca.MX.sym("thrust_lower", n_thrusters),
        ca.MX.sym("thrust_upper", n_thrusters),
    )
    graph = post_graph(model, phase, problem, inp, z, skip, offset, discrete, allocation)
    post = ca.Function(
        f"{name}_post",
        [*inp.values(), z, skip, offset, *discrete, *allocation],
        graph.values(),
        [*inp.as_dict(), *POST_INPUTS],
        list(STEP_OUTPUTS),
    )

    steps = constrained_steps(phase)
    assert steps == list(range(phase.horizon - 1, -1, -phase.constraint_stride))[::-1]
    return CompactKernels(
        prologue=prologue,
        output_row=output_row,
        input_response=input_response,
        free_response=free_response,
        same_lag=same_lag,
        lag=lag,
        gradient=gradient,
        soft_rows=soft,
        ldp_row=ldp_row,
        thrust_rows=thrust_rows,
        thrust_bounds=thrust_bounds,
        constants=constants,
        post=post,
        n=n,
        m=m,
        p=p,
        moves=moves,
        horizon=phase.horizon,
        stride=phase.constraint_stride,
        rows_per_step=rows_per_step,
        n_thrust=n_thrust,
        n_soft=n_soft,
        foh=foh,
        n_thrusters=n_thrusters,
        inputs_form=inputs_form,
    )
