"""The condensing's two carries (issue 34): the input response V (n x m, on its structural
pattern) and the output rows G = C A^s (p x n) pose the same QP; the pattern holds every
V_s; the rule picks the cheaper; the C step's thrust rows are the Jacobian's copies."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from uuv_casadi.codegen.export import example_inputs
from uuv_casadi.formulation import prediction
from uuv_casadi.formulation.compact import check_thrust_placement
from uuv_casadi.formulation.condensing import QP_OUTPUTS, carries_inputs
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import build_phase_solvers


def _block_lag_model(rng, n_body: int, m: int):
    """A rigid body coupled to a per-input lag: A = [[A_bb, A_bl], [0, A_ll]] with A_ll
    block diagonal (each input's two lag states), B only on its input's lag states."""
    n = n_body + 2 * m
    a = np.zeros((n, n))
    a[:n_body, :] = rng.normal(size=(n_body, n))
    for i in range(m):
        lag = [n_body + i, n_body + m + i]
        a[np.ix_(lag, lag)] = rng.normal(size=(2, 2))
    b = np.zeros((n, m))
    for i in range(m):
        b[n_body + i, i] = rng.normal()
    return a, b


def test_the_input_response_pattern_holds_every_step():
    """V_{s+1} = A V_s + B stays on the pattern over 60 steps (numpy, dense), the pattern
    is closed under A, and it is no larger than the entries V actually reaches."""
    rng = np.random.default_rng(3)
    a, b = _block_lag_model(rng, n_body=5, m=3)
    pattern = prediction.input_response_pattern(
        ca.sparsify(ca.DM(a)).sparsity(), [ca.sparsify(ca.DM(b)).sparsity()]
    )
    mask = np.array(ca.DM(pattern, 1.0)) > 0
    a = a / np.abs(np.linalg.eigvals(a)).max()  # bounded powers
    v, reached = np.zeros_like(b), np.zeros_like(mask)
    for _ in range(60):
        v = a @ v + b
        reached |= v != 0
    assert not (reached & ~mask).any()
    assert (reached == mask).all()  # generic values: every structural entry is reached
    closed = (np.abs(a) > 0).astype(float) @ mask.astype(float) > 0
    assert not (closed & ~mask).any()
    # each input's response never reaches another input's lag states
    assert mask[5:, :].sum() == 2 * 3


def test_the_rule_picks_the_cheaper_carry():
    """m (A's entries in V's columns + V's) against p (nnz A + nnz B0 + nnz B1): a sparse
    per-input lag carries V, a dense B with many inputs and one output carries G."""
    rng = np.random.default_rng(4)
    a, b = _block_lag_model(rng, n_body=12, m=6)
    sp = (
        ca.sparsify(ca.DM(a)).sparsity(),
        ca.sparsify(ca.DM(b)).sparsity(),
        ca.Sparsity(a.shape[0], 6),
    )
    assert prediction.propagates_inputs(*sp, p=6)
    dense = ca.Sparsity.dense(8, 8), ca.Sparsity.dense(8, 6), ca.Sparsity(8, 6)
    assert not prediction.propagates_inputs(*dense, p=1)  # 6 * (64 + 8) > 1 * (64 + 48)


@pytest.mark.parametrize("phase", list(Phase))
def test_both_carries_give_the_same_qp(scenario, monkeypatch, phase):
    """The paper vehicle's condensed QP (qp_data's every output) with the input response
    and with the output rows forced instead: the same to 1e-12 of each output's scale
    (their sums differ in order only)."""
    results = {}
    for carry in (True, False):
        with monkeypatch.context() as patch:
            patch.setattr(prediction, "propagates_inputs", lambda *_, c=carry, **__: c)
            solver = build_phase_solvers(scenario.vehicle, scenario.mpc)[phase]
        parts = solver.problem.qp_parts
        assert carries_inputs(solver.problem.kernels.prologue) is carry
        steps = example_inputs(solver, 4)
        results[carry] = [[np.array(v) for v in parts.qp_data(*step.values())] for step in steps]
    for with_v, with_g in zip(results[True], results[False], strict=True):
        for name, x, y in zip(QP_OUTPUTS, with_v, with_g, strict=True):
            finite = np.isfinite(y)
            assert (np.isfinite(x) == finite).all(), name
            scale = max(1.0, np.abs(y[finite]).max()) if finite.any() else 1.0
            np.testing.assert_allclose(x[finite], y[finite], rtol=0, atol=1e-12 * scale)


def test_a_thrust_row_placement_other_than_the_jacobian_is_refused():
    """check_thrust_placement accepts the Jacobian of prediction.thrust and refuses the
    same block with one entry moved."""
    m, moves, n_thrusters = 2, 3, 3
    pinv = ca.SX.sym("pinv", n_thrusters, m)
    du, u_end = ca.SX.sym("du", m, moves), ca.SX.sym("u_end", m)
    planned = prediction.thrust(pinv, prediction.plan(u_end, du))
    rows = ca.vertcat(ca.jacobian(planned, ca.vec(du)).T, ca.SX(1, n_thrusters * moves))
    check_thrust_placement(rows, pinv, moves)
    wrong = ca.SX(rows)
    wrong[0, n_thrusters], wrong[1, n_thrusters] = rows[1, n_thrusters], rows[0, n_thrusters]
    with pytest.raises(AssertionError):
        check_thrust_placement(wrong, pinv, moves)
