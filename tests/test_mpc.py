"""The per-phase MPC: QP vs IPOPT on recorded states, phase swap, failure fallback."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uuv_casadi.controller.interface import Measurement, Reference
from uuv_casadi.controller.mpc import MpcController, resample_moves
from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.phase import Phase, PredictionModel
from uuv_casadi.formulation.qp import Formulation
from uuv_casadi.formulation.signature import StepInputs, call_step
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.model.layout import PAPER_CONTROL
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.tracking import tracking_run

from .conftest import scenario_variant

CONTROLLER = PAPER_CONTROL.state


@pytest.fixture(scope="module")
def record(scenario, qp_solvers):
    """40 s of closed-loop tracking from rest: 20 s long phase, then short."""
    return tracking_run(scenario, qp_solvers, duration_s=40.0, switch_time_s=20.0)


def _sample(record, phase, count):
    steps = record.phase_inputs(phase)
    return [steps[i] for i in np.linspace(0, len(steps) - 1, count).astype(int)]


def _with_far_reference(step: StepInputs, shift_m=20.0) -> StepInputs:
    """A recorded step with the reference moved away: saturates thrusters, tilts the plan."""
    ref = np.array(step.ref, dtype=float)
    ref[0] += shift_m
    ref[1] -= shift_m
    return dataclasses.replace(step, ref=ref)


def _measurement(step: StepInputs) -> Measurement:
    return Measurement(np.asarray(step.x)[: CONTROLLER.size])


def _reference(step: StepInputs) -> Reference:
    return Reference(step.ref, np.ravel(step.depth_limit), float(step.psi_ms))


@pytest.mark.parametrize("phase", list(Phase))
def test_qp_agrees_with_ipopt_on_recorded_states(scenario, qp_solvers, record, phase):
    """The condensed QP (DAQP) and IPOPT on the uncondensed recursion: same minimiser."""
    ipopt = build_phase_solvers(scenario.vehicle, scenario.mpc, Formulation.IPOPT_REFERENCE)[phase]
    steps = _sample(record, phase, 5)
    steps.append(_with_far_reference(steps[-1]))
    for k, step in enumerate(steps):
        qp_out = call_step(qp_solvers[phase].function, step)
        ip_out = call_step(ipopt.function, step)
        du_qp, du_ip = qp_out.du, ip_out.du
        scale = max(np.abs(du_ip).max(), 1.0)
        np.testing.assert_allclose(du_qp, du_ip, rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(qp_out.y_pred, ip_out.y_pred, rtol=0, atol=1e-6 * scale)
        assert qp_out.residual.item() <= 1e-6
        plan = step.u_end[:, None] + np.cumsum(du_qp, axis=1)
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
    assert record.phases[k - 1] is Phase.LONG and record.phases[k] is Phase.SHORT
    step = record.inputs[k]
    np.testing.assert_allclose(step.u_end, record.tau[k - 1])  # u_end = the last command
    assert np.abs(step.du_guess).max() > 0  # warm start: the resampled previous plan
    du0 = call_step(qp_solvers[Phase.SHORT].function, step).du[:, 0]
    np.testing.assert_allclose(record.tau[k], record.tau[k - 1] + du0, atol=1e-9)
    limits = np.array(list(max_generalised_force(scenario.vehicle).values()))
    assert np.all(np.abs(du0) <= 0.05 * limits), du0 / limits


def test_swap_resamples_the_plan_as_warm_start(scenario, qp_solvers, record):
    """After set_phase, the next step's grid is the new phase's, its warm start is the rest
    of the previous plan resampled onto that grid, and x_prev is one *new* period back."""
    controller = MpcController(qp_solvers, scenario.vehicle.thrusters.lag, Phase.LONG)
    steps = record.phase_inputs(Phase.LONG)
    controller.step(_measurement(steps[5]), _reference(steps[5]))
    rest = controller.plan
    assert rest is not None and rest.shape == (5, 3) and np.abs(rest).max() > 0
    controller.set_phase(Phase.SHORT)
    spec = controller.next_spec
    assert spec.dt == pytest.approx(0.1) and spec.horizon == 60
    short = record.phase_inputs(Phase.SHORT)[0]
    out = controller.step(_measurement(steps[6]), _reference(short))
    assert out.phase is Phase.SHORT and out.dt == pytest.approx(0.1)
    np.testing.assert_allclose(out.inputs.du_guess, resample_moves(rest, 0.25, 0.1, 4))
    x_now, x_then = out.inputs.x, steps[5].x[: CONTROLLER.size]
    np.testing.assert_allclose(
        out.inputs.x_prev[: CONTROLLER.size],
        x_now[: CONTROLLER.size] - (x_now[: CONTROLLER.size] - x_then) * 0.1 / 0.25,
    )


def test_resample_moves_preserves_the_cumulative_input():
    moves = np.tile([1.0, 2.0, 3.0, 4.0], (5, 1))
    same = resample_moves(moves, 0.25, 0.25, 4)
    np.testing.assert_allclose(same, moves)
    finer = resample_moves(moves, 0.2, 0.1, 8)
    np.testing.assert_allclose(np.cumsum(finer, axis=1)[0], [1, 1, 3, 3, 6, 6, 10, 10])
    # long moves +10 at 0 s, +20 at 0.25 s, +30 at 0.5 s from now on the 0.1 s grid:
    # +10 at 0, nothing at 0.1 and 0.2, +20 at 0.3 (0.25 <= 0.3).
    coarse = np.array([[10.0, 20.0, 30.0]] * 5)
    np.testing.assert_allclose(resample_moves(coarse, 0.25, 0.1, 4)[0], [10.0, 0.0, 0.0, 20.0])


def test_solver_failure_falls_back_to_previous_plan(scenario, qp_solvers, record):
    controller = MpcController(qp_solvers, scenario.vehicle.thrusters.lag, Phase.LONG)
    step = record.phase_inputs(Phase.LONG)[5]
    measurement, reference = _measurement(step), _reference(step)
    first = controller.step(measurement, reference)
    assert first.ok
    rest = controller.plan
    bad = measurement.state.copy()
    bad[CONTROLLER["u"]] = np.nan
    second = controller.step(Measurement(bad), reference)
    assert not second.ok and controller.failures == 1
    assert np.all(np.isnan(second.y_pred))
    np.testing.assert_allclose(second.tau_end - first.tau_end, rest[:, 0])
    third = controller.step(Measurement(bad), reference)
    np.testing.assert_allclose(third.tau_end - second.tau_end, rest[:, 1])
    assert controller.failures == 2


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
            lambda d: d["mpc"]["phases"]["long"]["weights"]["raw"].update(move=0),
            r"phases\.long\.weights\.raw\.move: expected weights in \(0, ",
        ),
        (
            lambda d: d["mpc"].update(model="fancy"),
            r"mpc\.model: expected one of 'improved', 'traditional'",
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
    mpc = dataclasses.replace(scenario.mpc, model=PredictionModel.TRADITIONAL)
    solvers = build_phase_solvers(scenario.vehicle, mpc)
    assert solvers[Phase.LONG].problem.layout.names == CONTROLLER.names


def test_nmpc_plans_toward_the_reference(scenario, record):
    """The nonlinear MPC (IPOPT on RK4 of the nonlinear model): a feasible plan that ends
    closer to the reference than it starts, and first moves of the same sign as the QP's."""
    nmpc = build_phase_solvers(scenario.vehicle, scenario.mpc, Formulation.NMPC)[Phase.LONG]
    qp = build_phase_solvers(scenario.vehicle, scenario.mpc)[Phase.LONG]
    step = _with_far_reference(record.phase_inputs(Phase.LONG)[10], shift_m=3.0)
    out = call_step(nmpc.function, step)
    du, y_pred = out.du, out.y_pred
    assert out.residual.item() <= 1e-4 and np.all(np.isfinite(du))
    horizontal = CONTROLLER.index(("x", "y"))
    start_error = np.linalg.norm(step.x[horizontal] - step.ref[:2, -1])
    end_error = np.linalg.norm(y_pred[:2, -1] - step.ref[:2, -1])
    assert end_error < 0.5 * start_error
    du_qp = call_step(qp.function, step).du
    big = np.abs(du_qp[:, 0]) > 20.0
    assert np.all(np.sign(du[big, 0]) == np.sign(du_qp[big, 0]))
