"""The per-phase MPC: QP vs IPOPT on recorded states, phase swap, failure fallback."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uuv_casadi.controller.mpc import MpcController, resample_moves
from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.tracking import controller_state, tracking_run

from .conftest import scenario_variant


@pytest.fixture(scope="module")
def record(scenario, qp_solvers):
    """40 s of closed-loop tracking from rest: 20 s long phase, then short."""
    return tracking_run(scenario, qp_solvers, duration_s=40.0, switch_time_s=20.0)


def _sample(record, phase, count):
    steps = record.phase_inputs(phase)
    return [steps[i] for i in np.linspace(0, len(steps) - 1, count).astype(int)]


def _with_far_reference(step, shift_m=20.0):
    """A recorded step with the reference moved away: saturates thrusters, tilts the plan."""
    ref = np.array(step[4], dtype=float)
    ref[0] += shift_m
    ref[1] -= shift_m
    return (*step[:4], ref, *step[5:])


@pytest.mark.parametrize("phase", ["long", "short"])
def test_qp_agrees_with_ipopt_on_recorded_states(scenario, qp_solvers, record, phase):
    """The condensed QP (DAQP) and IPOPT on the uncondensed recursion: same minimiser."""
    ipopt = build_phase_solvers(scenario.vehicle, scenario.mpc, backend="ipopt")[phase]
    steps = _sample(record, phase, 5)
    steps.append(_with_far_reference(steps[-1]))
    for k, step in enumerate(steps):
        qp_out = [np.array(o) for o in qp_solvers[phase].function(*step)]
        ip_out = [np.array(o) for o in ipopt.function(*step)]
        du_qp, du_ip = qp_out[0], ip_out[0]
        scale = max(np.abs(du_ip).max(), 1.0)
        np.testing.assert_allclose(du_qp, du_ip, rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(qp_out[1], ip_out[1], rtol=0, atol=1e-6 * scale)
        assert qp_out[3].item() <= 1e-6
        plan = step[3][:, None] + np.cumsum(du_qp, axis=1)
        thrust = np.abs(qp_solvers[phase].problem.allocation_pinv @ plan)
        assert thrust.max() <= 600.0 + 1e-6
        if k == len(steps) - 1:  # the far reference: the hard thrust limit is active
            assert thrust.max() == pytest.approx(600.0, abs=1e-4)


def test_tracking_run_converges_and_stays_feasible(record):
    errors = np.array(record.poses) - np.array(record.refs)
    assert all(record.ok)
    assert np.abs(errors[-50:, :3]).max() < 0.5  # within 0.5 m after 40 s from 7 m away


def test_phase_swap_is_continuous(scenario, qp_solvers, record):
    """The first input after the swap = the last input + the new solution's first move (no
    restart from zero), the warm start is the resampled plan, and the move is small."""
    from uuv_casadi.model.derived import max_generalised_force

    t = np.array(record.times)
    k = int(np.searchsorted(t, 20.0))
    assert record.phases[k - 1] == "long" and record.phases[k] == "short"
    step = record.inputs[k]
    np.testing.assert_allclose(step[3], record.tau[k - 1])  # u_end = the last command
    assert np.abs(step[7]).max() > 0  # warm start: the resampled previous plan, not zeros
    du0 = np.array(qp_solvers["short"].function(*step)[0])[:, 0]
    np.testing.assert_allclose(record.tau[k], record.tau[k - 1] + du0, atol=1e-9)
    limits = np.array(list(max_generalised_force(scenario.vehicle).values()))
    assert np.all(np.abs(du0) <= 0.05 * limits), du0 / limits


def test_swap_resamples_the_plan_as_warm_start(scenario, qp_solvers):
    controller = MpcController(qp_solvers, scenario.vehicle.thrusters.lag, "long")
    controller._plan = np.array([[0.0, 10.0, 20.0, 30.0]] * 5)
    controller._x_prev = np.zeros(20)
    controller.set_phase("short")
    controller._swap("short", np.zeros(10))
    # long moves still to come: +10 at 0 s, +20 at 0.25 s, +30 at 0.5 s from now;
    # on the 0.1 s grid: +10 at 0, nothing at 0.1 and 0.2, +20 at 0.3 (0.25 <= 0.3).
    np.testing.assert_allclose(controller._warm_start(4)[0], [10.0, 0.0, 0.0, 20.0])
    assert controller.dt == pytest.approx(0.1) and controller.horizon == 60


def test_resample_moves_preserves_the_cumulative_input():
    moves = np.tile([1.0, 2.0, 3.0, 4.0], (5, 1))
    same = resample_moves(moves, 0.25, 0.25, 4)
    np.testing.assert_allclose(same, moves)
    finer = resample_moves(moves, 0.2, 0.1, 8)
    np.testing.assert_allclose(np.cumsum(finer, axis=1)[0], [1, 1, 3, 3, 6, 6, 10, 10])


def test_solver_failure_falls_back_to_previous_plan(scenario, qp_solvers, record):
    controller = MpcController(qp_solvers, scenario.vehicle.thrusters.lag, "long")
    step = record.phase_inputs("long")[5]
    x10 = step[0][:10]
    ref, limit, psi = step[4], step[5], step[6]
    first = controller.step(x10, ref, limit, psi)
    assert first.ok
    plan = controller._plan.copy()
    bad = x10.copy()
    bad[0] = np.nan
    second = controller.step(bad, ref, limit, psi)
    assert not second.ok and controller.failures == 1
    np.testing.assert_allclose(second.tau_end - first.tau_end, plan[:, 1])
    third = controller.step(bad, ref, limit, psi)
    np.testing.assert_allclose(third.tau_end - second.tau_end, plan[:, 2])
    assert controller.failures == 2


def test_controller_state_selects_reduced_states():
    x = np.arange(24.0)
    np.testing.assert_array_equal(controller_state(x), [0, 1, 2, 4, 5, 6, 7, 8, 10, 11])


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: d["mpc"]["phases"]["long"].update(dt=-0.25),
            r"mpc\.phases\.long\.dt: expected dt > 0",
        ),
        (
            lambda d: d["mpc"]["phases"]["short"].update(moves=80),
            r"phases\.short\.moves: expected 1 <= Nc <= Np",
        ),
        (
            lambda d: d["mpc"]["phases"]["long"].update(hold="soh"),
            r"phases\.long\.hold: expected one of",
        ),
        (
            lambda d: d["mpc"]["phases"]["long"].update(move_weight=0),
            r"move_weight: expected r_w > 0",
        ),
        (
            lambda d: d["mpc"].update(model="fancy"),
            r"mpc\.model: expected 'improved' or 'traditional'",
        ),
        (
            lambda d: d["mpc"]["phases"]["long"]["constraints"].update(pitch_max_deg=95),
            r"pitch_max_deg: expected an angle",
        ),
    ],
)
def test_bad_phase_spec(tmp_path, edit, message):
    with pytest.raises(ConfigError, match=message):
        load_scenario(scenario_variant(tmp_path, edit))


def test_traditional_model_builds_ten_state_solvers(scenario):
    mpc = dataclasses.replace(scenario.mpc, model="traditional")
    solvers = build_phase_solvers(scenario.vehicle, mpc)
    assert solvers["long"].problem.n_states == 10


def test_nmpc_plans_toward_the_reference(scenario, record):
    """The nonlinear MPC (IPOPT on RK4 of the nonlinear model): a feasible plan that ends
    closer to the reference than it starts, and first moves of the same sign as the QP's."""
    nmpc = build_phase_solvers(scenario.vehicle, scenario.mpc, backend="nmpc")["long"]
    qp = build_phase_solvers(scenario.vehicle, scenario.mpc)["long"]
    step = _with_far_reference(record.phase_inputs("long")[10], shift_m=3.0)
    du, y_pred, _, residual, _ = (np.array(o) for o in nmpc.function(*step))
    assert residual.item() <= 1e-4 and np.all(np.isfinite(du))
    start_error = np.linalg.norm(step[0][5:7] - step[4][:2, -1])
    end_error = np.linalg.norm(y_pred[:2, -1] - step[4][:2, -1])
    assert end_error < 0.5 * start_error
    du_qp = np.array(qp.function(*step)[0])
    big = np.abs(du_qp[:, 0]) > 20.0
    assert np.all(np.sign(du[big, 0]) == np.sign(du_qp[big, 0]))
