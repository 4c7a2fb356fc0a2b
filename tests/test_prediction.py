"""The shared prediction rules (`formulation.prediction`) against independent answers."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from uuv_casadi.discretisation.hold import Hold, Method, discretise
from uuv_casadi.formulation import prediction
from uuv_casadi.formulation.phase import ConstraintSpec, PhaseSpec
from uuv_casadi.formulation.qp import Formulation, build_step_function
from uuv_casadi.formulation.signature import StepInputs, call_step
from uuv_casadi.formulation.solvers import thrust_limits
from uuv_casadi.formulation.weights import RawWeights, WeightRule, Weights
from uuv_casadi.model.thrusters import thrust_allocation
from uuv_casadi.scheduling.qlpv import build_controller_model

DT = 0.25  # [s]
HORIZON, MOVES = 7, 3


def _num(expr) -> np.ndarray:
    return np.array(ca.DM(expr))


def _moves(rng, m=2):
    """u_end (m) and dU (m x Nc) [N]."""
    return rng.normal(size=m) * 50, rng.normal(size=(m, MOVES)) * 20


def _piecewise_input(u_end, du, hold: Hold):
    """u(t) [N] as the plant sees it: ZOH holds v_j on [j dt, (j+1) dt); FOH ramps linearly
    through u_end at t = 0 and v_j at t = (j + 1) dt; after the last move, v_{Nc-1}."""
    v = u_end[:, None] + np.cumsum(du, axis=1)
    knots = np.hstack([u_end[:, None], v])

    def u(t: float) -> np.ndarray:
        j = int(t // DT)
        if hold is Hold.ZOH:
            return v[:, min(j, MOVES - 1)]
        if j >= MOVES:
            return v[:, -1]
        s = t / DT - j
        return (1 - s) * knots[:, j] + s * knots[:, j + 1]

    return u


def _interval_ends(u, j: int) -> tuple[np.ndarray, np.ndarray]:
    """(u0, u1) of the line through u(t) on interval j, read at its start and middle (exact
    for an input that is constant or linear there, and no read at a jump)."""
    u0 = u(j * DT)
    return u0, 2 * u((j + 0.5) * DT) - u0


def test_plan_is_u_end_plus_the_summed_moves():
    rng = np.random.default_rng(1)
    u_end, du = _moves(rng, m=5)
    expected = u_end[:, None] + np.cumsum(du, axis=1)
    np.testing.assert_allclose(_num(prediction.plan(ca.DM(u_end), ca.DM(du))), expected, 1e-15)
    samples = _num(prediction.input_samples(ca.DM(u_end), ca.DM(du)))
    np.testing.assert_array_equal(samples[:, 0], u_end)


@pytest.mark.parametrize("hold", list(Hold))
def test_interval_inputs_follow_the_hold(hold):
    """Start and end input of every interval, read off the plant's input u(t)."""
    rng = np.random.default_rng(2)
    u_end, du = _moves(rng)
    samples = prediction.input_samples(ca.DM(u_end), ca.DM(du))
    u = _piecewise_input(u_end, du, hold)
    for j in range(HORIZON):
        got = [_num(v).ravel() for v in prediction.interval_inputs(samples, j, hold)]
        np.testing.assert_allclose(got, _interval_ends(u, j), rtol=1e-14, atol=1e-12)


@pytest.mark.parametrize("hold", list(Hold))
def test_last_interval_inputs_follow_the_hold(hold):
    """Over t_{k-1} -> t_k the plant held u_start (ZOH) or ramped u_start -> u_end (FOH)."""
    u_start, u_end = np.array([10.0, -4.0]), np.array([30.0, 2.0])

    def u(t: float) -> np.ndarray:  # t in [0, DT): time since t_{k-1}
        return u_start if hold is Hold.ZOH else u_start + t / DT * (u_end - u_start)

    got = prediction.last_interval_inputs(ca.DM(u_start), ca.DM(u_end), hold)
    np.testing.assert_allclose([_num(v).ravel() for v in got], _interval_ends(u, 0))


@pytest.mark.parametrize("hold", list(Hold))
def test_rollout_matches_the_analytic_solution_of_a_diagonal_system(hold):
    """x_i' = -lam_i x_i + (B u)_i with u linear over an interval has, per interval,
    x(dt) = e x0 + (B u0) (1 - e)/lam + (B (u1 - u0))/dt (dt/lam - (1 - e)/lam^2),
    e = exp(-lam dt); the rollout of the exactly discretised model must reproduce it."""
    rng = np.random.default_rng(3)
    lam = np.array([0.3, 1.5, 4.0])
    b = rng.normal(size=(3, 2))
    u_end, du = _moves(rng)
    x0, d = rng.normal(size=3), rng.normal(size=3) * 1e-2
    disc = discretise(np.diag(-lam), b, DT, hold, Method.EXACT)
    samples = prediction.input_samples(ca.DM(u_end), ca.DM(du))

    def step(x, u0, u1):
        a, b0, b1 = (ca.DM(v) for v in (disc.A, disc.B0, disc.B1))
        return prediction.one_step(a, b0, b1, x, u0, u1, ca.DM(d))

    got = _num(prediction.rollout(step, ca.DM(x0), samples, HORIZON, hold))

    u = _piecewise_input(u_end, du, hold)
    e = np.exp(-lam * DT)
    phi1, phi2 = (1 - e) / lam, DT / lam - (1 - e) / lam**2
    x, expected = x0, []
    for j in range(HORIZON):
        u0, u1 = _interval_ends(u, j)
        x = e * x + (b @ u0) * phi1 + (b @ (u1 - u0)) / DT * phi2 + d
        expected.append(x)
    np.testing.assert_allclose(got, np.array(expected).T, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("hold", list(Hold))
def test_rollout_matches_an_integration_of_a_coupled_system(hold):
    """A general A: the rollout of the model discretised by scipy's expm against an ODE
    integration of x' = A x + B u(t) with the plant's input, plus d per step."""
    rng = np.random.default_rng(4)
    a = rng.normal(size=(4, 4)) - 2 * np.eye(4)
    b = rng.normal(size=(4, 2))
    u_end, du = _moves(rng)
    x0, d = rng.normal(size=4), rng.normal(size=4) * 1e-2
    n, m = b.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n], big[:n, n : n + m], big[n : n + m, n + m :] = a * DT, b * DT, np.eye(m)
    top = scipy.linalg.expm(big)[:n]
    phi, gamma1, gamma2 = top[:, :n], top[:, n : n + m], top[:, n + m :]
    b0, b1 = (gamma1 - gamma2, gamma2) if hold is Hold.FOH else (gamma1, np.zeros((n, m)))
    samples = prediction.input_samples(ca.DM(u_end), ca.DM(du))

    def step(x, u0, u1):
        return prediction.one_step(ca.DM(phi), ca.DM(b0), ca.DM(b1), x, u0, u1, ca.DM(d))

    got = _num(prediction.rollout(step, ca.DM(x0), samples, HORIZON, hold))

    u = _piecewise_input(u_end, du, hold)
    x, expected = x0, []
    for j in range(HORIZON):
        u0, u1 = _interval_ends(u, j)
        sol = scipy.integrate.solve_ivp(
            lambda t, y, u0=u0, u1=u1: a @ y + b @ (u0 + (t / DT) * (u1 - u0)),
            (0.0, DT),
            x,
            method="DOP853",
            rtol=1e-13,
            atol=1e-13,
        )
        x = sol.y[:, -1] + d
        expected.append(x)
    np.testing.assert_allclose(got, np.array(expected).T, rtol=1e-8, atol=1e-9)


def test_outputs_pick_the_rows_of_c_exactly():
    c = np.zeros((2, 4))
    c[0, 3] = c[1, 1] = 1.0
    states = ca.DM([[1.0, 2.0], [np.inf, -3.0], [5.0, np.nan], [7.0, 8.0]])
    np.testing.assert_array_equal(_num(prediction.outputs(c, states)), [[7.0, 8.0], [np.inf, -3.0]])


def test_thrust_rows_and_their_violations_against_numpy(vehicle):
    """Per thruster and move, in vec order (all thrusters of move 0 first), with limits that
    differ by thruster and sign, so a wrong tiling shows."""
    rng = np.random.default_rng(5)
    pinv = thrust_allocation(vehicle)
    n_thr = pinv.shape[0]
    u_end, du = _moves(rng, m=pinv.shape[1])
    lower, upper = -rng.uniform(50, 600, n_thr), rng.uniform(50, 600, n_thr)
    thrust = prediction.thrust(pinv, prediction.plan(ca.DM(u_end), ca.DM(du)))
    expected = pinv @ (u_end[:, None] + np.cumsum(du, axis=1))  # n_thr x Nc
    np.testing.assert_allclose(_num(thrust).ravel(), expected.ravel(order="F"), rtol=1e-12)

    low, high = prediction.thrust_bounds(lower, upper, MOVES)
    violation = _num(prediction.thrust_violation(thrust, low, high)).ravel()
    np.testing.assert_allclose(
        violation[: n_thr * MOVES], (expected - upper[:, None]).ravel(order="F"), rtol=1e-12
    )
    np.testing.assert_allclose(
        violation[n_thr * MOVES :], (lower[:, None] - expected).ravel(order="F"), rtol=1e-12
    )


def test_thrust_limits_of_the_vehicle(vehicle):
    lower, upper = thrust_limits(vehicle)
    limit = vehicle.thrusters.max_thrust_N
    np.testing.assert_array_equal(upper, np.full(len(vehicle.thrusters.units), limit))
    np.testing.assert_array_equal(lower, -upper)


@pytest.mark.parametrize("hold", list(Hold))
def test_one_step_residual_recovers_the_disturbance(hold):
    """x generated by the one-step model plus a disturbance w over the last interval, with
    the hold's inputs: the raw residual is w."""
    rng = np.random.default_rng(6)
    a, b0, b1 = rng.normal(size=(3, 3)), rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    if hold is Hold.ZOH:
        b1 = np.zeros((3, 2))
    x_prev, w = rng.normal(size=3), rng.normal(size=3)
    u_start, u_end = rng.normal(size=2), rng.normal(size=2)
    u1 = u_end if hold is Hold.FOH else u_start
    x = a @ x_prev + b0 @ u_start + b1 @ u1 + w
    last = prediction.last_interval_inputs(ca.DM(u_start), ca.DM(u_end), hold)
    matrices = (ca.DM(v) for v in (a, b0, b1))
    raw = prediction.one_step_residual(*matrices, ca.DM(x), ca.DM(x_prev), *last)
    np.testing.assert_allclose(_num(raw).ravel(), w, atol=1e-12)


def test_filtered_residual_is_the_exponential_average():
    """d_k = g raw_k + (1 - g) d_{k-1} has the closed form
    d_k = (1 - g)^k d_0 + sum_i g (1 - g)^(k - i) raw_i."""
    rng = np.random.default_rng(7)
    g, raws, d0 = 0.1, rng.normal(size=(40, 3)), rng.normal(size=3)
    d = ca.DM(d0)
    for raw in raws:
        d = prediction.filtered_residual(ca.DM(raw), d, g)
    k = len(raws)
    weights = g * (1 - g) ** (k - 1 - np.arange(k))
    expected = (1 - g) ** k * d0 + weights @ raws
    np.testing.assert_allclose(_num(d).ravel(), expected, rtol=1e-12)
    unfiltered = prediction.filtered_residual(ca.DM(raws[0]), ca.DM(d0), 1.0)
    np.testing.assert_array_equal(_num(unfiltered).ravel(), raws[0])


def _far_step(model, spec: PhaseSpec) -> StepInputs:
    """At rest at 6 m depth, the reference 30 m ahead and 10 m to port: the thrusters
    saturate."""
    n, m = model.n_states, model.n_inputs
    x = model.output_matrix.T @ np.array([0.0, 0.0, 6.0, 0.0, 0.0])
    ref = np.tile(np.array([[30.0], [-10.0], [6.0], [0.0], [0.0]]), spec.horizon)
    return StepInputs(
        x=x, x_prev=x, u_start=np.zeros(m), u_end=np.zeros(m), ref=ref,
        depth_limit=np.full((1, spec.horizon), 20.0), psi_ms=np.zeros((1, 1)),
        du_guess=np.zeros((m, spec.moves)), d_prev=np.zeros(n), d_gain=np.ones((1, 1)),
        current=np.zeros(3),
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("hold", list(Hold))
def test_condensed_qp_keeps_per_thruster_per_sign_limits(vehicle, hold):
    """Limits that differ by thruster and sign: the condensed QP's plan stays within each
    one (numpy on the returned moves), reaches at least one, and agrees with IPOPT on the
    uncondensed problem."""
    model = build_controller_model(vehicle)
    # the paper's weights: with them the far reference saturates a thruster
    spec = PhaseSpec(
        dt=DT,
        hold=hold,
        horizon=24,
        moves=MOVES,
        constraints=ConstraintSpec(),
        weights=Weights(WeightRule.RAW, raw=RawWeights((1.0, 1.0, 1.0, 10.0, 50.0), 0.0007)),
    )
    pinv = thrust_allocation(vehicle)
    n_thr = pinv.shape[0]
    upper = np.linspace(150.0, 400.0, n_thr)
    lower = -upper[::-1] * 0.7
    step = _far_step(model, spec)
    outs = {}
    for formulation in (Formulation.CONDENSED_QP, Formulation.IPOPT_REFERENCE):
        fn, problem = build_step_function(
            f"t_{formulation.value}", model, spec, pinv, lower, upper, formulation
        )
        np.testing.assert_array_equal(problem.thrust_lower_N, lower)
        outs[formulation] = call_step(fn, step)
    qp = outs[Formulation.CONDENSED_QP]
    assert qp.residual.item() <= 1e-6
    thrust = pinv @ (step.u_end[:, None] + np.cumsum(qp.du, axis=1))
    assert np.all(thrust <= upper[:, None] + 1e-6) and np.all(thrust >= lower[:, None] - 1e-6)
    gap = np.minimum(upper[:, None] - thrust, thrust - lower[:, None])
    assert gap.min() <= 1e-4  # a limit is active
    ipopt = outs[Formulation.IPOPT_REFERENCE]
    scale = max(np.abs(ipopt.du).max(), 1.0)
    np.testing.assert_allclose(qp.du, ipopt.du, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize(
    ("lower", "upper", "match"),
    [
        (-np.ones(5), np.ones(6), "thrust limits"),
        (np.ones(6), np.ones(6), "lower <= 0 <= upper"),
        (-np.ones(6), -np.ones(6), "lower <= 0 <= upper"),
    ],
)
def test_bad_thrust_limits_are_refused(vehicle, lower, upper, match):
    model = build_controller_model(vehicle)
    spec = PhaseSpec(dt=DT, hold=Hold.ZOH, horizon=4, moves=2)
    with pytest.raises(ValueError, match=match):
        build_step_function("bad", model, spec, thrust_allocation(vehicle), lower, upper)
