"""The prediction's rules, each written once for every formulation (docs/paper.md §6).

The condensed QP (`formulation.condensing`) and the Opti formulations (`formulation.qp`)
pose one problem; these pure functions on CasADi expressions (SX, MX or DM alike) are
what they share: the plan of inputs, the hold over an interval, the rollout of the
one-step model, the hard thrust rows and the filtered one-step residual d.

Units: inputs u and moves dU are generalised forces [N, N m] in the controller's input
order; thrust is per thruster [N]; states follow the controller layout (SI); d is a
state increment over one step (the units of x).
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from uuv_casadi.discretisation.hold import Hold


def plan_matrix(moves: int) -> np.ndarray:
    """triu(1) (Nc x Nc): dU @ this = the moves summed up to each column."""
    return np.triu(np.ones((moves, moves)))


def plan(u_end, du):
    """The plan v_0..v_{Nc-1} (m x Nc) [N, N m]: v_j = u_end + sum_{i<=j} dU_i, i.e.
    u_end 1' + dU triu(1); after the last move the input stays at v_{Nc-1}."""
    moves = du.shape[1]
    return u_end @ ca.DM.ones(1, moves) + du @ ca.sparsify(ca.DM(plan_matrix(moves)))


def input_samples(u_end, du):
    """[u_end, v_0, ..., v_{Nc-1}] (m x (Nc + 1)) [N, N m]: the input held now, then the
    plan (`plan`'s v_j, summed move by move: Nc additions of m, which in generated code
    is cheaper than the product with triu(1)); what `interval_inputs` reads."""
    samples = [u_end]
    for k in range(du.shape[1]):
        samples.append(samples[-1] + du[:, k])
    return ca.horzcat(*samples)


def interval_inputs(samples, j: int, hold: Hold) -> tuple:
    """(u0, u1): the input at the start and the end of prediction interval j
    (t_{k+j} -> t_{k+j+1}) [N, N m], `samples` from `input_samples`. FOH ramps
    samples[j] -> samples[j+1] (from u_end at t_k to v_0 at t_{k+1}); ZOH holds the move
    applied at t_{k+j}, samples[j+1] = v_j. Beyond the last move the input is held."""
    last = samples.shape[1] - 1
    u1 = samples[:, min(j + 1, last)]
    u0 = samples[:, min(j, last)] if hold is Hold.FOH else u1
    return u0, u1


def last_interval_inputs(u_start, u_end, hold: Hold) -> tuple:
    """(u0, u1) over the last control interval t_{k-1} -> t_k [N, N m]: FOH ramps
    u_start -> u_end, ZOH holds u_start (= u_end, the step signature's convention)."""
    return (u_start, u_end) if hold is Hold.FOH else (u_start, u_start)


def one_step(a, b0, b1, x, u0, u1, d):
    """x[j+1] = A x[j] + B0 u[j] + B1 u[j+1] + d: the discretised model (B1 = 0 for ZOH,
    `discretisation.hold`) plus the one-step residual d."""
    return a @ x + b0 @ u0 + b1 @ u1 + d


def rollout(step: Callable, x, samples, horizon: int, hold: Hold):
    """Predicted states x_1..x_Np (n x Np): `step(x, u0, u1)` (`one_step`, or any model
    over one interval) applied Np times from x_0 = x, with the inputs `interval_inputs`
    says. A step may instead return (x_next, y_next), e.g. a kernel that also takes the
    outputs in its own scalar code; the rollout then stacks the y_next (p x Np)."""
    records, state = [], x
    for j in range(horizon):
        out = step(state, *interval_inputs(samples, j, hold))
        state, record = out if isinstance(out, tuple | list) else (out, out)
        records.append(record)
    return ca.horzcat(*records)


def outputs(output_matrix: np.ndarray, states):
    """y = C x for each column of `states` [m, rad]; C as a sparse constant, so a row
    picks its states exactly (no 0 * x, which is NaN for an infinite x)."""
    return ca.sparsify(ca.DM(output_matrix)) @ states


def thrust(allocation_pinv, planned):
    """Per-thruster thrust of each planned input, vec(B_c^+ plan) (thrusters * Nc) [N],
    move by move: the rows of the hard thrust constraint. `allocation_pinv` is a numpy
    matrix (a constant of the graph) or a CasADi symbol (the allocation as a runtime
    parameter: the compact C step's, `formulation.compact`)."""
    pinv = allocation_pinv if isinstance(allocation_pinv, ca.SX | ca.MX) else ca.DM(allocation_pinv)
    return ca.vec(pinv @ planned)


def thrust_bounds(lower_N, upper_N, moves: int):
    """The per-thruster limits [N] tiled over the moves in `thrust`'s row order (numpy
    arrays, or CasADi columns for the runtime-parameter form)."""
    if isinstance(lower_N, ca.SX | ca.MX):
        return ca.repmat(lower_N, moves, 1), ca.repmat(upper_N, moves, 1)
    return np.tile(lower_N, moves), np.tile(upper_N, moves)


def thrust_violation(thrust_N, lower_N: np.ndarray, upper_N: np.ndarray):
    """(thrust - upper; lower - thrust) [N]: the thrust rows' violations, each <= 0 when
    lower <= thrust <= upper (the bounds as from `thrust_bounds`)."""
    if not isinstance(upper_N, ca.SX | ca.MX):
        lower_N, upper_N = ca.DM(lower_N), ca.DM(upper_N)
    return ca.vertcat(thrust_N - upper_N, lower_N - thrust_N)


def one_step_residual(a, b0, b1, x, x_prev, u0, u1):
    """d_raw = x - A x_prev - B0 u0 - B1 u1: what the linear one-step model missed over
    the last interval (u0, u1 from `last_interval_inputs`)."""
    return x - a @ x_prev - b0 @ u0 - b1 @ u1


def filtered_residual(raw, d_prev, gain):
    """d = g d_raw + (1 - g) d_prev: the one-step residual low-passed with gain g in
    (0, 1] (g = 1: the paper's d = d_raw)."""
    return gain * raw + (1 - gain) * d_prev


def input_response_pattern(a: ca.Sparsity, drives: list[ca.Sparsity]) -> ca.Sparsity:
    """The structural non-zeros of every input response V_s (n x m, `propagates_inputs`):
    the smallest pattern S holding the drives with A S inside S (a vehicle's lag states
    of one input stay that input's, so V keeps B's pattern there)."""
    ones = ca.DM(a, 1.0)
    pattern = ca.DM(drives[0], 1.0)
    for drive in drives[1:]:
        pattern = pattern + ca.DM(drive, 1.0)
    while True:
        grown = ones @ pattern + pattern
        if grown.nnz() == pattern.nnz():
            return grown.sparsity()
        pattern = ca.DM(grown.sparsity(), 1.0)


def propagates_inputs(a: ca.Sparsity, b0: ca.Sparsity, b1: ca.Sparsity, p: int) -> bool:
    """Whether the condensing carries the input response V_s (n x m, on
    `input_response_pattern`'s entries) rather than the output rows G_s = C A^s (p x n):
    the gain blocks are R_s = C V_s with V_1 = B_first, V_{s+1} = A V_s + B_sum (B_first
    = B1, B_sum = B0 + B1 for FOH; both B0 for ZOH), or R_s = Q_s (+ Q'_s) from G_s B0
    (and G_s B1). Whichever costs fewer multiply-adds per step on the discrete model's
    stored entries: A's entries in V's columns plus V's (the drive), against
    p (nnz_A + nnz_B0 + nnz_B1). Both are the same sums of the same model; a vehicle whose
    inputs each drive a few lag states carries V."""
    drives = [b0, b1] if b1.nnz() else [b0]
    pattern = input_response_pattern(a, drives)
    column_nnz = np.diff(np.array(a.colind()))
    cost_v = int(sum(column_nnz[k] for k in pattern.row())) + pattern.nnz()
    return cost_v < p * (a.nnz() + b0.nnz() + b1.nnz())
