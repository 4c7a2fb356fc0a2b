"""A first-order thruster lag, G(s) = gain / (tau s + 1), as published sets state one
(uuv_simulator: 0.05 s, UWSim: 0.2 s): loaded as such, flown by the plant, predicted by the
MPC, discretised exactly and run by the C runtime; and the lag's 2 % settling time from its
step response, for either order. Truth: the analytic 1 - exp(-t/tau), scipy.signal."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml
from scipy import signal

from uuv_casadi.controller.interface import ControllerKind, Measurement, Reference
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.discretisation.lag import lag_discrete
from uuv_casadi.errors import ConfigError
from uuv_casadi.model.derived import SETTLING_BAND, settling_time, summary
from uuv_casadi.model.params import RpmLag
from uuv_casadi.model.plant import build_plant
from uuv_casadi.model.thrusters import lag_step_response, thrust_to_rpm
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scheduling.qlpv import build_controller_model
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import ROOT, TINY_PHASE, Recording

TAU = 0.05  # uuv_simulator's thruster time constant [s]
LAG_LINE = re.compile(r"^  lag: \{gain: 900\.0, a1: 54\.0, a0: 900\.0\}.*$", re.MULTILINE)


def first_order_vehicle(tmp_path: Path, lag: str = f"{{time_constant_s: {TAU}}}") -> Path:
    """models/bluerov2.yaml with its shared second-order lag replaced by `lag`."""
    text = (ROOT / "models" / "bluerov2.yaml").read_text()
    assert len(LAG_LINE.findall(text)) == 1
    path = tmp_path / "first_order.yaml"
    path.write_text(LAG_LINE.sub(f"  lag: {lag}", text))
    return path


def first_order_scenario(tmp_path: Path, duration_s: float = 6.0) -> Path:
    """configs/bluerov2_six_thrusters.yaml on the first-order vehicle, both phases
    `TINY_PHASE`, flown for `duration_s`."""
    phases = {p: dict(TINY_PHASE) for p in ("long", "short")}
    data = {
        "base": str(ROOT / "configs" / "bluerov2_six_thrusters.yaml"),
        "vehicle": str(first_order_vehicle(tmp_path)),
        "mpc": {"phases": phases},
        "simulation": {"duration_s": duration_s},
        "controllers": {"qlpv_backend": "casadi"},
    }
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def fo_vehicle(tmp_path_factory):
    return load_vehicle(first_order_vehicle(tmp_path_factory.mktemp("fo")))


def test_a_first_order_lag_loads_as_one_time_constant(fo_vehicle, tmp_path):
    lag = fo_vehicle.thrusters.lag
    assert (lag.order, lag.time_constant_s, lag.gain, lag.a1, lag.a0) == (1, TAU, 1.0, None, None)
    assert lag.dc_gain == 1.0 and lag.damping_ratio is None
    np.testing.assert_array_equal(lag.poles, [-1 / TAU])
    # per unit: UWSim's 0.2 s on one thruster, the shared second-order lag on the others
    data = yaml.safe_load((ROOT / "models" / "bluerov2.yaml").read_text())
    data["thrusters"]["units"][2]["lag"] = {"time_constant_s": 0.2, "gain": 0.98}
    path = tmp_path / "per_unit.yaml"
    path.write_text(yaml.safe_dump(data))
    lags = load_vehicle(path).thrusters.lags
    assert [g.order for g in lags] == [2, 2, 1, 2, 2, 2]
    assert (lags[2].time_constant_s, lags[2].dc_gain) == (0.2, 0.98)


@pytest.mark.parametrize(
    ("lag", "message"),
    [
        ("{time_constant_s: 0.0}", r"thrusters\.lag\.time_constant_s: expected a positive"),
        ("{time_constant_s: -0.05}", r"thrusters\.lag\.time_constant_s: expected a positive"),
        ("{time_constant_s: 1.0e-5}", r"thrusters\.lag\.time_constant_s: expected 0\.0001 <="),
        ("{time_constant_s: 5000.0}", r"thrusters\.lag\.time_constant_s: expected .* <= 1000 s"),
        ("{time_constant_s: .nan}", r"thrusters\.lag\.time_constant_s"),
        ("{time_constant_s: 0.05, gain: 3.0}", r"thrusters\.lag\.gain: expected a DC gain gain"),
        ("{time_constant_s: 0.05, a1: 54.0}", r"thrusters\.lag\.a1: expected either"),
        ("{gain: 900.0, a1: 54.0}", r"thrusters\.lag\.a0: missing: a lag is either"),
        ("{}", r"thrusters\.lag\.gain: missing: a lag is either time_constant_s"),
    ],
)
def test_a_bad_lag_is_one_line_naming_its_key(tmp_path, lag, message):
    path = first_order_vehicle(tmp_path, lag)
    with pytest.raises(ConfigError, match=message) as info:
        load_vehicle(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


def test_the_plant_lags_each_rpm_as_one_minus_exp(fo_vehicle):
    """Every unit's rpm after a step command from rest, integrated with the whole plant
    (CVODES, tight tolerances), against gain n_cmd (1 - exp(-t/tau)); the unused second
    state stays 0 and so does the measured force rate."""
    plant = build_plant(fo_vehicle)
    thr = fo_vehicle.thrusters
    n = plant.n_thrusters
    t_cmd = np.linspace(-20.0, 30.0, n)  # every unit within its limits, both signs
    x = ca.SX.sym("x", plant.n_states)
    ode = plant.rhs(x, ca.DM(t_cmd), ca.DM.zeros(3))
    times = np.linspace(0.0, 5 * TAU, 11)
    integ = ca.integrator(
        "step", "cvodes", {"x": x, "ode": ode}, 0.0, times[1:], {"abstol": 1e-12, "reltol": 1e-12}
    )
    states = np.array(integ(x0=np.zeros(plant.n_states))["xf"]).T
    rpm_cmd = np.array(thrust_to_rpm(thr, ca.DM(t_cmd))).ravel()
    expected = rpm_cmd * -np.expm1(-times[1:, None] / TAU)
    rpm, rate = states[:, 12 : 12 + n], states[:, 12 + n :]
    np.testing.assert_allclose(rpm, expected, rtol=1e-8, atol=1e-6 * np.abs(rpm_cmd).max())
    assert not rate.any()
    forces = np.array(plant.forces(states[-1])).ravel()
    assert not forces[forces.size // 2 :].any()
    x_dot = np.array(plant.rhs(states[-1], t_cmd, np.zeros(3))).ravel()
    np.testing.assert_allclose(x_dot[12 : 12 + n], (rpm_cmd - rpm[-1]) / TAU, rtol=1e-12)


@pytest.mark.parametrize("hold", list(Hold))
@pytest.mark.parametrize(
    ("tau", "gain", "dt"), [(0.05, 1.0, 0.1), (0.2, 0.98, 0.25), (2.0, 1.1, 0.1)]
)
def test_the_discrete_lag_is_scipys_exact_discretisation(hold, tau, gain, dt):
    """y+ against scipy.signal.cont2discrete of gain / (tau s + 1) (its FOH state is
    y - D u_k+1: hold.py's docstring), a = exp(-dt/tau); the second state unused."""
    d = lag_discrete(RpmLag(gain=gain, time_constant_s=tau), dt, hold)
    ad, bd, _, dd, _ = signal.cont2discrete(
        tuple(np.array([[v]]) for v in (-1 / tau, gain / tau, 1.0, 0.0)), dt, method=hold.value
    )
    a, b1 = ad.item(), dd.item()
    b0 = bd.item() - a * b1
    assert a == pytest.approx(np.exp(-dt / tau), rel=1e-15)
    np.testing.assert_allclose([d.a[0, 0], d.b0[0], d.b1[0]], [a, b0, b1], rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(d.a, np.diag([d.a[0, 0]] * 2))
    assert d.b0[1] == d.b1[1] == 0.0
    if hold is Hold.ZOH:
        assert d.b1[0] == 0.0
    assert (d.b0[0] + d.b1[0]) / (1 - d.a[0, 0]) == pytest.approx(gain, rel=1e-13)  # DC gain


def test_the_controller_model_predicts_a_first_order_lag(fo_vehicle):
    """The MPC's lag rows: tau' = (gain U - tau)/tau_c on every commanded force, the rate
    states decoupled and undriven."""
    model = build_controller_model(fo_vehicle)
    m = model.n_inputs
    names = model.layout.names
    lag_rows = [names.index(f"lag_{n}") for n in model.control.input_names]
    rate_rows = [names.index(f"lag_{n}_dot") for n in model.control.input_names]
    p = np.zeros(model.n_states)
    a = np.array(model.a_matrix(p, np.zeros(3)))
    b = np.array(model.b_matrix(p))
    np.testing.assert_array_equal(a[np.ix_(lag_rows, lag_rows)], -np.eye(m) / TAU)
    np.testing.assert_array_equal(a[np.ix_(rate_rows, rate_rows)], -np.eye(m) / TAU)
    assert not np.delete(a[lag_rows + rate_rows], lag_rows + rate_rows, axis=1).any()
    assert not a[np.ix_(lag_rows, rate_rows)].any() and not a[np.ix_(rate_rows, lag_rows)].any()
    np.testing.assert_array_equal(b[lag_rows], np.eye(m) / TAU)
    assert not b[rate_rows].any()


def test_an_mpc_on_a_first_order_vehicle_flies_and_tracks_its_lag(tmp_path):
    """The scenario loads (plant step against 1/tau), the MPC's steps solve, and its lag
    estimate without rpm feedback advances by exp(-dt/tau) on the commands it sent."""
    scenario = load_scenario(first_order_scenario(tmp_path))
    assert scenario.vehicle.thrusters.lag.order == 1
    solvers = build_controller(scenario, ControllerKind.QLPV_MPC).solvers
    mpc = MpcController(solvers, scenario.vehicle.thrusters.lag)
    m = mpc.n_inputs
    state = np.zeros(mpc.control.state.size)
    horizon = solvers[mpc.phase].spec.horizon
    target = np.zeros((mpc.control.n_outputs, horizon))
    target[0] = 0.5  # half a metre ahead
    reference = Reference(target, np.full(horizon, 100.0), 0.0)
    lag = np.zeros(2 * m)
    decay = np.exp(-solvers[mpc.phase].spec.dt / TAU)
    for _ in range(4):
        command = mpc.step(Measurement(state), reference)
        assert command.ok and np.isfinite(command.tau_end).all()
        d = mpc.lags[mpc.phase]
        lag = np.concatenate([d.a[0, 0] * lag[:m] + d.b0[0] * command.tau_start
                              + d.b1[0] * command.tau_end, np.zeros(m)])  # fmt: skip
        np.testing.assert_allclose(mpc.full_state(state)[-2 * m :], lag, rtol=1e-12, atol=1e-12)
        assert d.a[0, 0] == pytest.approx(decay, rel=1e-15)
    assert command.tau_end[0] > 0  # it pushes towards the target


def test_a_first_order_vehicle_flies_a_closed_loop(tmp_path):
    """6 s of the BlueROV2 docking on the first-order vehicle, rpm feedback on: the plant's
    rpm rates stay 0 and every step solves."""
    scenario = load_scenario(first_order_scenario(tmp_path))
    controller = Recording(build_controller(scenario, ControllerKind.QLPV_MPC))
    rows = []
    run_mission(scenario, controller, ControllerKind.QLPV_MPC, seed=1, on_row=rows.append)
    assert controller.failures == 0 and len(controller.steps) >= 20
    m = controller.inner.n_inputs
    for _, measurement, _ in controller.steps:
        assert measurement.lag is not None and not measurement.lag[m:].any()
    assert rows


@pytest.mark.parametrize(
    "lag",
    [
        RpmLag(gain=2000.0, a1=120.0, a0=2000.0),  # poles 100 and 20 rad/s
        RpmLag(gain=0.56, a1=1.14, a0=0.57),  # the paper's, 2.7 % overshoot
        RpmLag(gain=900.0, a1=54.0, a0=900.0),  # the BlueROV2's, zeta 0.9
        RpmLag(gain=100.0, a1=20.0, a0=100.0),  # critically damped
        RpmLag(gain=1.0, a1=0.2, a0=1.0),  # zeta 0.1: many crossings of the band
        RpmLag(time_constant_s=TAU),
        RpmLag(time_constant_s=0.2, gain=0.98),
    ],
)
def test_settling_time_is_the_step_responses_last_exit_from_the_band(lag):
    """settling_time against scipy.signal.step on a fine grid (the last sample outside
    2 % of the final value and the next one bracket it), and lag_step_response against
    the same step response."""
    ts = settling_time(lag, SETTLING_BAND)
    num = [lag.gain]
    den = [lag.time_constant_s, 1.0] if lag.order == 1 else [1.0, lag.a1, lag.a0]
    t = np.linspace(0.0, 2.0 * ts, 100_001)
    _, y = signal.step(signal.TransferFunction(num, den), T=t)
    y = y / lag.dc_gain
    np.testing.assert_allclose(lag_step_response(lag, t), y, atol=1e-9)
    last = np.flatnonzero(np.abs(y - 1.0) > SETTLING_BAND)[-1]
    assert t[last] - 1e-12 <= ts <= t[last + 1] + 1e-12  # within one sample (2e-5 ts)


def test_an_overdamped_pair_settles_in_its_slow_poles_time():
    """100 and 20 rad/s: 0.207 s, not 4 / (zeta omega_n) = 0.067 s (issue 32)."""
    lag = RpmLag(gain=2000.0, a1=120.0, a0=2000.0)
    assert 4.0 / (lag.damping_ratio * lag.natural_frequency_rad_s) == pytest.approx(0.0667, 1e-3)
    assert settling_time(lag, SETTLING_BAND) == pytest.approx(0.207, abs=1e-3)
    assert settling_time(RpmLag(time_constant_s=TAU), 0.02) == pytest.approx(TAU * np.log(50))


def test_model_show_states_the_first_order_lag(fo_vehicle, capsys, tmp_path):
    from uuv_casadi.cli import main

    lag = summary(fo_vehicle)["lag"]
    assert lag == {
        "order": 1,
        "time_constant_s": TAU,
        "natural_frequency_rad_s": 1 / TAU,
        "damping_ratio": None,
        "dc_gain": 1.0,
        "settling_time_2pct_s": pytest.approx(TAU * np.log(50), rel=1e-12),
    }
    assert main(["model", "show", str(first_order_vehicle(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "rpm lag: first order, tau = 0.05 s, DC gain = 1, 2 % settling = 0.1956 s" in out


def test_the_second_order_form_is_unchanged(vehicle):
    """The paper's lag still loads as a pair, with the same properties as before."""
    lag = vehicle.thrusters.lag
    assert (lag.order, lag.time_constant_s) == (2, None)
    assert dataclasses.astuple(lag) == (0.56, 1.14, 0.57, None)
    np.testing.assert_array_equal(lag.poles, np.roots([1.0, 1.14, 0.57]))


@pytest.mark.slow
def test_the_c_runtime_runs_the_first_order_lag_like_mpc_controller(tmp_path):
    """The SIL program of the first-order vehicle (its generated configuration: a = exp(-dt/
    tau), the second state undriven) over 6 s of recorded closed-loop inputs, with and
    without rpm feedback: commands equal to `MpcController`'s to 1e-9."""
    from uuv_casadi.codegen.controller_export import sil_program
    from uuv_casadi.formulation.phase import Phase
    from uuv_casadi.formulation.solvers import build_phase_solvers

    from .test_sil import assert_same_commands, fly, sil

    path = first_order_scenario(tmp_path)
    scenario = load_scenario(path)
    recorder = Recording(build_controller(scenario, ControllerKind.QLPV_MPC))
    run_mission(scenario, recorder, ControllerKind.QLPV_MPC, seed=1)
    blind = [(p, dataclasses.replace(m, lag=None), r) for p, m, r in recorder.steps]
    vehicle, lag = scenario.vehicle, scenario.vehicle.thrusters.lag
    program = sil_program(build_phase_solvers(vehicle, scenario.mpc), vehicle, True, str(path))
    source = (program.parent / "uuv_controller_config.c").read_text()
    assert f"lag: first order, time constant {TAU:.17g} s" in source
    assert f"{np.exp(-0.1 / TAU):.17g}" in source  # the short phase's exp(-dt/tau)
    c_solvers = build_controller(scenario, ControllerKind.QLPV_MPC, execution="c").solvers
    for steps in (recorder.steps, blind):
        controller = sil(program)
        try:
            theirs = fly(controller, steps)
        finally:
            controller.close()
        assert_same_commands(theirs, fly(MpcController(c_solvers, lag), steps))
    assert {p for p, _, _ in recorder.steps} <= {Phase.LONG, Phase.SHORT}
