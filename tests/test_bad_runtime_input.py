"""Non-finite values at run time: the step flags them, the controllers never pass them on,
the estimator rejects them, and the mission declares a failure instead of flying blind."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from uuv_casadi.codegen.compiled import compiled_solver
from uuv_casadi.codegen.export import example_inputs
from uuv_casadi.controller.interface import ControllerKind, Measurement, Reference
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.controller.pid import PidBaseline
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import STEP_INPUTS, call_step
from uuv_casadi.guidance.sensors import OpticalSensor, UsblSensor
from uuv_casadi.model.layout import PAPER_CONTROL, rpm_names
from uuv_casadi.model.plant import build_plant
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import PAPER, short_paper_scenario

#: The paper scenario's PID (its stated gains, configs/paper_docking.yaml).
PAPER_PID = load_scenario(PAPER).settings.controllers.pid

CONTROLLER, INPUT_NAMES = PAPER_CONTROL.state, PAPER_CONTROL.input_names

pytestmark = pytest.mark.slow

BAD = (math.nan, math.inf, -math.inf, 1e300)


@pytest.fixture(scope="module")
def backends(qp_solvers):
    """Each phase's step in CasADi and compiled C (the session's build cache)."""
    return {
        (phase, where): solver if where == "casadi" else compiled_solver(solver)
        for phase, solver in qp_solvers.items()
        for where in ("casadi", "c")
    }


@pytest.mark.parametrize("name", STEP_INPUTS)
def test_every_non_finite_step_input_is_flagged_by_every_backend(backends, name):
    """NaN, +-inf or 1e300 anywhere in any input: the generated C refuses the step (status
    INPUT_REFUSED, so casadi.external raises; `test_input_rule` reads the status itself).
    CasADi's step answers residual +inf for NaN or +-inf; with 1e300 its residual is never
    NaN, and an answer it accepts is finite."""
    for (phase, where), solver in backends.items():
        good = example_inputs(solver, 3)[1]
        assert call_step(solver.function, good).residual.item() <= 1e-6
        for bad in BAD:
            value = np.array(getattr(good, name), dtype=float, copy=True)
            value.flat[value.size // 2] = bad
            inputs = dataclasses.replace(good, **{name: value})
            context = f"{phase.value}/{where}: {name} = {bad}"
            if where == "c":
                with pytest.raises(RuntimeError, match="Evaluation failed"):
                    call_step(solver.function, inputs)
                continue
            out = call_step(solver.function, inputs)
            residual = out.residual.item()
            if math.isfinite(bad):  # huge but finite: an answer that claims success is finite
                finite = all(np.all(np.isfinite(v)) for v in out.values())
                assert not math.isnan(residual) and (residual > 1e-4 or finite), context
            else:
                assert residual == math.inf, context


def test_controller_never_commands_a_non_finite_force(scenario, qp_solvers):
    """A non-finite measurement, lag or reference is a failed step: the previous plan's next
    move, counted; the command stays finite and within the first plan's reach."""
    controller = MpcController(qp_solvers, scenario.vehicle.thrusters.lag, Phase.LONG)
    step = example_inputs(qp_solvers[Phase.LONG], 3)[2]
    state = np.asarray(step.x)[: CONTROLLER.size]
    reference = Reference(step.ref, np.ravel(step.depth_limit), float(step.psi_ms))
    first = controller.step(Measurement(state), reference)
    assert first.ok
    for k, bad in enumerate(BAD[:3]):
        corrupt = state.copy()
        corrupt[k] = bad
        out = controller.step(Measurement(corrupt), reference)
        assert (
            not out.ok and np.all(np.isfinite(out.tau_end)) and np.all(np.isfinite(out.tau_start))
        )
    pose = np.array(reference.pose, copy=True)
    pose[4, 0] = math.nan
    out = controller.step(Measurement(state), dataclasses.replace(reference, pose=pose))
    assert not out.ok and np.all(np.isfinite(out.tau_end))
    assert controller.failures == 4 and controller.rejected_inputs == 4


def test_pid_holds_its_last_force_on_non_finite_input():
    pid = PidBaseline(PAPER_PID, PAPER_CONTROL)
    pose = np.zeros(CONTROLLER.size)
    target = Reference(np.ones((5, 1)), np.array([20.0]), 0.0)
    good = pid.step(Measurement(pose), target)
    for bad in BAD[:3]:
        corrupt = pose.copy()
        corrupt[CONTROLLER["psi"]] = bad
        out = pid.step(Measurement(corrupt), target)
        assert not out.ok and np.array_equal(out.tau_end, good.tau_end)
    again = pid.step(Measurement(pose), target)  # the loops did not absorb the bad steps
    assert again.ok and np.all(np.isfinite(again.tau_end))
    assert pid.failures == 3


def test_plant_saturation_gives_no_thrust_for_nan(vehicle):
    plant = build_plant(vehicle)
    x = np.zeros(plant.n_states)
    cmd = np.array([math.nan, math.inf, -math.inf, 100.0, -1e9, 0.0])
    _, rate_names = rpm_names(plant.n_thrusters)
    rpm_rate = np.array(plant.rhs(x, cmd, np.zeros(3))).ravel()[plant.layout.index(rate_names)]
    limit = vehicle.thrusters.max_thrust_N
    expected = np.array([0.0, limit, -limit, 100.0, -limit, 0.0])
    rated = vehicle.thrusters.rated_rpm
    lag = vehicle.thrusters.lag
    # from rest the rpm acceleration is gain * commanded rpm, signed like the thrust
    commanded_rpm = np.sign(expected) * rated * np.sqrt(np.abs(expected) / limit)
    np.testing.assert_allclose(rpm_rate, lag.gain * commanded_rpm, rtol=1e-12, atol=1e-9)


def _short(duration_s: float = 40.0):
    scenario = short_paper_scenario()
    sim = dataclasses.replace(scenario.settings.simulation, duration_s=duration_s)
    return dataclasses.replace(
        scenario, settings=dataclasses.replace(scenario.settings, simulation=sim)
    )


def _rows_finite(result) -> bool:
    return all(all(math.isfinite(row[name]) for name in INPUT_NAMES) for row in result.rows)


@pytest.mark.parametrize("kind", [ControllerKind.QLPV_MPC, ControllerKind.PID])
def test_lost_navigation_is_a_sensor_fault_not_blind_flight(monkeypatch, kind):
    """From t = 10 s the navigation reads NaN: no command is ever non-finite and the mission
    fails with `sensor_fault` about a second later (MissionConfig.sensor_fault_limit_s)."""
    scenario = _short()
    from uuv_casadi.guidance.sensor_suite import SensorSuite
    from uuv_casadi.guidance.sensors import NavigationSensor

    real = NavigationSensor.measure_many

    def broken(self, states):
        own = real(self, states)
        return own if broken.t < 10.0 else np.full_like(own, math.nan)

    broken.t = 0.0
    real_period = SensorSuite.period

    def period(self, times, nav_truths, ms_etas):
        broken.t = times[0]
        return real_period(self, times, nav_truths, ms_etas)

    monkeypatch.setattr(NavigationSensor, "measure_many", broken)
    monkeypatch.setattr(SensorSuite, "period", period)
    result = run_mission(scenario, build_controller(scenario, kind), kind)
    assert result.failure_cause == "sensor_fault", (result.failure_cause, result.events[-2:])
    assert 10.0 < result.rows[-1]["t"] < 12.5
    assert _rows_finite(result)
    assert result.estimator["skipped_no_navigation"] > 0


@pytest.mark.parametrize("source", ["usbl", "optical"])
def test_non_finite_fixes_never_reach_the_estimate(monkeypatch, source):
    """Every fourth fix of one sensor is NaN, inf or 1e300: all are rejected as invalid, the
    estimate stays finite, the controller never fails and the short mission still docks."""
    scenario = _short(150.0)
    sensor = UsblSensor if source == "usbl" else OpticalSensor
    real = sensor.step
    count = [0]

    def corrupting(self, t, uuv_eta, ms_eta, ms_point_earth=None):
        fix = real(self, t, uuv_eta, ms_eta, ms_point_earth)
        if fix is None:
            return None
        count[0] += 1
        if count[0] % 4:
            return fix
        bad = BAD[(count[0] // 4) % len(BAD)]
        return dataclasses.replace(fix, rel_pos=np.full(3, bad))

    monkeypatch.setattr(sensor, "step", corrupting)
    kind = ControllerKind.QLPV_MPC
    result = run_mission(scenario, build_controller(scenario, kind), kind)
    assert result.success, (result.failure_cause, result.events[-2:])
    assert result.estimator["invalid"] >= count[0] // 4 > 0
    assert result.solver_failures == 0 and _rows_finite(result)
    started = [r for r in result.rows if math.isfinite(r["est_ms_x"])]
    assert started and all(abs(r["est_ms_x"] - r["ms_x"]) < 5.0 for r in started)


def test_a_mid_run_exception_ends_the_run_with_its_files(monkeypatch, tmp_path):
    """A solver that raises mid-run: failure_cause 'error', the message kept, and the run's
    files (timeseries, events, metrics, figures) written."""
    from uuv_casadi.reporting import run_to_dir

    scenario = _short(20.0)
    import uuv_casadi.reporting as reporting

    real = reporting.build_controller

    def exploding(scenario, kind, execution=None):
        controller = real(scenario, kind, execution)
        step, calls = controller.step, [0]

        def failing(*args):
            calls[0] += 1
            if calls[0] > 30:
                raise ArithmeticError("boom\nsecond line")
            return step(*args)

        controller.step = failing
        return controller

    monkeypatch.setattr(reporting, "build_controller", exploding)
    result, metrics = run_to_dir(scenario, ControllerKind.PID, tmp_path, progress=False)
    assert metrics["failure_cause"] == "error" and "ArithmeticError: boom" in metrics["error"]
    assert "\n" not in metrics["error"]
    for name in ("timeseries.csv", "events.json", "metrics.json", "tracking.png"):
        assert (tmp_path / name).is_file(), name
    assert len(result.rows) == 30
