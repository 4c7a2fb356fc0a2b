"""The ``faults:`` timeline (`scenario.faults`, `simulation.faults`): each fault changes the
plant or a sensor by exactly what it states, from the first control tick at or after its
time; without a timeline nothing changes; bad entries are one line naming file and key."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.guidance.sensor_suite import FixReading, SensorTick
from uuv_casadi.guidance.sensors import FixSource, RelativeFix
from uuv_casadi.model.dynamics import mass_matrix
from uuv_casadi.model.layout import rpm_names
from uuv_casadi.model.plant import build_plant
from uuv_casadi.model.thrusters import allocation_matrix, control_layout
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.plant_truth import flown_plant
from uuv_casadi.simulation.faults import FaultTimeline, fault_plant

from .conftest import PAPER, assert_refused_in_one_line

SHORT = (
    "simulation: {duration_s: 12, plant_execution: casadi}\ncontrollers: {qlpv_backend: casadi}\n"
)


def _scenario(tmp_path: Path, faults: str, extra: str = SHORT, name: str = "f.yaml") -> Path:
    path = tmp_path / name
    path.write_text(f"base: {PAPER}\n{extra}faults:\n{faults}")
    return path


def _state(n: int, rpm: float = 0.0) -> np.ndarray:
    """A moving vehicle at 6 m depth, rolled and pitched a little, its propellers at rpm."""
    x = np.zeros(12 + 2 * n)
    x[:6] = [0.5, 0.2, 0.1, 0.05, 0.03, 0.04]
    x[6:12] = [1.0, -2.0, 6.0, 0.08, -0.06, 0.3]
    x[12 : 12 + n] = rpm * (1 + np.arange(n) / n)
    return x


def _nu_dot(plant, x, thrust, fault=None) -> np.ndarray:
    args = (x, thrust, np.zeros(3)) + (() if fault is None else (fault,))
    return np.array(plant.rhs(*args)).ravel()[:6]


def _neutral(n: int, share=None, gate=None, d_b: float = 0.0) -> np.ndarray:
    share = np.ones(n) if share is None else share
    gate = np.ones(n) if gate is None else gate
    return np.concatenate([share, gate, [d_b]])


def test_without_faults_the_plant_and_its_cache_name_are_the_models():
    scenario = load_scenario(PAPER)
    assert scenario.settings.faults == ()
    plant, name = fault_plant(scenario)
    nominal, nominal_name = flown_plant(scenario)
    assert name == nominal_name and plant.fault_size == 0
    assert plant.rhs.n_in() == 3 and plant.rhs.name() == nominal.rhs.name()


def test_a_neutral_fault_input_gives_the_nominal_plant_to_the_bit():
    vehicle = load_scenario(PAPER).vehicle
    nominal, faulty = build_plant(vehicle), build_plant(vehicle, faults=True)
    n = nominal.n_thrusters
    assert faulty.fault_size == 2 * n + 1
    x, thrust = _state(n, rpm=300.0), np.linspace(-200.0, 300.0, n)
    a = np.array(nominal.rhs(x, thrust, [0.1, -0.2, 0.0])).ravel()
    b = np.array(faulty.rhs(x, thrust, [0.1, -0.2, 0.0], _neutral(n))).ravel()
    np.testing.assert_array_equal(a, b)


def test_a_degraded_unit_delivers_its_share_of_the_thrust_its_rpm_gives():
    """M (nu_dot_faulty - nu_dot) = B_i (k - 1) T_i(rpm): the unit's column of the
    allocation times the thrust it no longer delivers (Fossen's M nu_dot = tau - ...)."""
    vehicle = load_scenario(PAPER).vehicle
    plant = build_plant(vehicle, faults=True)
    n, unit, k = plant.n_thrusters, 4, 0.3
    x, thrust = _state(n, rpm=400.0), np.zeros(n)
    share = np.ones(n)
    share[unit] = k
    delta = _nu_dot(plant, x, thrust, _neutral(n, share=share)) - _nu_dot(
        plant, x, thrust, _neutral(n)
    )
    t_rpm = float(np.array(plant.thrust(x)).ravel()[unit])
    assert abs(t_rpm) > 10.0
    expected = allocation_matrix(vehicle.thrusters)[:, unit] * (k - 1) * t_rpm
    np.testing.assert_allclose(mass_matrix(vehicle) @ delta, expected, rtol=1e-9, atol=1e-9)


def test_a_stopped_unit_is_not_driven():
    vehicle = load_scenario(PAPER).vehicle
    plant = build_plant(vehicle, faults=True)
    n, unit = plant.n_thrusters, 2
    gate = np.ones(n)
    gate[unit] = 0.0
    x_dot = np.array(plant.rhs(_state(n), np.full(n, 100.0), np.zeros(3), _neutral(n, gate=gate)))
    rates = x_dot.ravel()[
        plant.layout.index(rpm_names(n)[1])
    ]  # a second-order lag: rpm'' from the command
    assert rates[unit] == 0.0 and np.all(np.delete(rates, unit) > 0)


def test_a_net_buoyancy_step_changes_the_heave_force_by_that_share_of_the_weight(tmp_path):
    """Level and at rest: M (nu_dot_step - nu_dot) has heave -x % W (up, NED) and nothing
    else (the paper vehicle's CB is above its CG); tilted and moving it equals the plant
    whose file states the same net buoyancy (`plant: net_buoyancy_pct`)."""
    pct = 1.5
    vehicle = load_scenario(PAPER).vehicle
    plant = build_plant(vehicle, faults=True)
    n, weight = plant.n_thrusters, vehicle.weight_N
    level = np.zeros(12 + 2 * n)
    level[8] = 6.0
    step = _neutral(n, d_b=pct / 100 * weight)
    force = mass_matrix(vehicle) @ (
        _nu_dot(plant, level, np.zeros(n), step) - _nu_dot(plant, level, np.zeros(n), _neutral(n))
    )
    np.testing.assert_allclose(force, [0, 0, -pct / 100 * weight, 0, 0, 0], atol=1e-9)
    path = tmp_path / "b.yaml"
    path.write_text(f"base: {PAPER}\nplant: {{net_buoyancy_pct: {pct}}}\n")
    stated, _ = flown_plant(load_scenario(path))
    x, thrust = _state(n, rpm=200.0), np.linspace(-50.0, 50.0, n)
    np.testing.assert_allclose(
        _nu_dot(plant, x, thrust, step), _nu_dot(stated, x, thrust), rtol=1e-12, atol=1e-12
    )


def test_the_timeline_stops_sticks_and_biases_from_its_tick(tmp_path):
    path = _scenario(
        tmp_path,
        "  - {t_s: 2.0, thruster: T3, kind: stop}\n"
        "  - {t_s: 2.0, thruster: T1, kind: stuck}\n"
        "  - {t_s: 1.0, usbl_bias_m: [0.5, -0.2, 0.1]}\n"
        "  - {t_s: 1.0, navigation_drift_m_s: [0.01, 0.02, 0.0]}\n"
        "  - {t_s: 3.0, dvl_bias_m_s: [0.05, 0.0, 0.0]}\n",
    )
    scenario = load_scenario(path)
    plant, _ = fault_plant(scenario)
    timeline = FaultTimeline(scenario, plant.layout)
    n = plant.n_thrusters
    x = _state(n, rpm=300.0)
    x[12 + n :] = 5.0
    assert not timeline.due(0.99)
    commanded = np.linspace(10.0, 60.0, n)
    timeline.commands(commanded * 0.5, commanded)
    assert timeline.due(1.0 - 1e-12)  # a tick a rounding before t_s is at it
    x = timeline.fire(1.0, x)
    assert [e["fault"] for e in timeline.events] == ["usbl_bias_m", "navigation_drift_m_s"]
    before = x
    x = timeline.fire(2.0, x)
    rpm, rate = plant.layout.index(rpm_names(n)[0]), plant.layout.index(rpm_names(n)[1])
    assert x[rpm[2]] == 0.0 and x[rate[2]] == 0.0 and x[rpm[3]] > 0  # T3 stopped at once
    assert float(np.array(plant.thrust(x)).ravel()[2]) == 0.0
    rows = list(control_layout(scenario.vehicle).controlled)  # the rpm feedback loses T3's
    lost = (
        allocation_matrix(scenario.vehicle.thrusters)[rows, 2]
        * np.array(plant.thrust(before)).ravel()[2]
    )
    feedback = np.array(plant.forces(x)).ravel() - np.array(plant.forces(before)).ravel()
    np.testing.assert_allclose(feedback[: len(rows)], -lost, rtol=1e-12, atol=1e-9)
    start, end = timeline.commands(np.full(n, -7.0), np.full(n, -9.0))
    assert start[0] == end[0] == commanded[0] and end[1] == -9.0  # T1 holds its last
    assert timeline.parameters()[n + 2] == 0.0  # T3's gate
    fix = RelativeFix(t=2.5, source=FixSource.USBL, rel_pos=np.array([10.0, 2.0, -3.0]),
                      rel_heading=None, confidence=1.0)  # fmt: skip
    tick = SensorTick(2.5, np.arange(12.0), (FixReading(fix, 0.3),))
    (seen,) = timeline.sensed([tick])
    np.testing.assert_allclose(seen.fixes[0].fix.rel_pos, [10.5, 1.8, -2.9], rtol=0, atol=1e-12)
    np.testing.assert_allclose(seen.navigation[:3], [0.015, 1.03, 2.0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(seen.navigation[3:], tick.navigation[3:])
    (later,) = timeline.sensed([SensorTick(5.0, np.zeros(12))])
    np.testing.assert_allclose(later.navigation[:3], [0.04, 0.08, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(timeline.current(np.array([0.2, 0.1, 0.0])), [0.2, 0.1, 0.0])
    timeline.fire(3.0, x)
    np.testing.assert_allclose(timeline.current(np.array([0.2, 0.1, 0.0])), [0.25, 0.1, 0.0])


def test_a_degraded_unit_is_logged_at_its_delivered_thrust(tmp_path):
    path = _scenario(tmp_path, "  - {t_s: 1.0, thruster: T5, kind: degraded, share: 0.4}\n")
    scenario = load_scenario(path)
    plant, _ = fault_plant(scenario)
    timeline = FaultTimeline(scenario, plant.layout)
    states = np.stack([_state(plant.n_thrusters, rpm) for rpm in (100.0, 300.0)], axis=1)
    nominal = np.asarray(build_plant(scenario.vehicle).thrust(states))
    timeline.fire(1.0, states[:, 0])
    logged = np.asarray(timeline.logged(plant).thrust(states))
    np.testing.assert_array_equal(logged[4], 0.4 * nominal[4])
    np.testing.assert_array_equal(np.delete(logged, 4, 0), np.delete(nominal, 4, 0))


def test_a_pid_run_with_a_thruster_stopped_flies_and_reports(tmp_path):
    """PID for 12 s, T3 (a vertical unit) stopped at 5 s, a USBL bias at 2.55 s and a
    navigation drift at 6 s: the events fire at the first control tick at or after their
    time, the stopped unit's thrust is zero from then in the timeseries, own navigation's
    error is the fault-free run's (the same noise draws) plus rate x (t - t_fired), and
    metrics.json and events.json say what fired when (about 2 s on a laptop core)."""
    from uuv_casadi.reporting import run_to_dir
    from uuv_casadi.simulation.mission_loop import run_mission
    from uuv_casadi.simulation.registry import build_controller

    path = _scenario(
        tmp_path,
        "  - {t_s: 5.0, thruster: T3, kind: stop}\n  - {t_s: 2.55, usbl_bias_m: [1, 0, 0]}\n"
        "  - {t_s: 6.0, navigation_drift_m_s: [0.05, -0.02, 0.0]}\n",
    )
    result, metrics = run_to_dir(
        load_scenario(path), ControllerKind.PID, tmp_path / "out", progress=False, plots=False,
        record=False,
    )  # fmt: skip
    assert result.error is None
    ts = result.timeseries()
    t, t3 = ts["t"], ts["T3"]
    faults = [e for e in result.events if e["kind"] == "fault"]
    assert [e["fault"] for e in faults] == ["usbl_bias_m", "thruster_stop", "navigation_drift_m_s"]
    for event, stated in zip(faults, (2.55, 5.0, 6.0), strict=True):
        assert event["t"] == t[t >= stated - 1e-9][0] and event["t"] - stated < 0.2
    fired = faults[1]["t"]
    assert np.all(t3[t >= fired] == 0.0) and np.abs(t3[t < fired]).max() > 1.0
    nominal_scenario = load_scenario(_scenario(tmp_path, "  []\n", name="n.yaml"))
    nominal = run_mission(
        nominal_scenario, build_controller(nominal_scenario, ControllerKind.PID), ControllerKind.PID
    ).timeseries()
    drifted = np.clip(t - faults[2]["t"], 0.0, None)
    for axis, rate in (("x", 0.05), ("y", -0.02), ("z", 0.0)):
        error = (ts[f"est_{axis}"] - ts[axis]) - (nominal[f"est_{axis}"] - nominal[axis])
        np.testing.assert_allclose(error, rate * drifted, rtol=0, atol=1e-12)
    written = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert [(f["fault"], f["t_s"], f["fired_s"]) for f in written["faults"]] == [
        ("thruster_stop", 5.0, fired), ("usbl_bias_m", 2.55, faults[0]["t"]),
        ("navigation_drift_m_s", 6.0, faults[2]["t"]),
    ]  # fmt: skip
    assert written["faults"][0]["unit"] == "T3"
    events = json.loads((tmp_path / "out" / "events.json").read_text())
    assert [e["t"] for e in events] == sorted(e["t"] for e in events)
    assert metrics["simulated_s"] == pytest.approx(12.0, abs=0.2)


@pytest.mark.parametrize(
    ("faults", "key", "expected"),
    [
        ("  - {t_s: 1, thruster: T9, kind: stop}\n", "faults[0].thruster", "no such thruster"),
        ("  - {t_s: 1, thruster: T1, kind: degraded, share: -0.1}\n", "faults[0].share",
         "[0, 1]"),
        ("  - {t_s: 1, thruster: T1, kind: explode}\n", "faults[0].kind", "'stop'"),
        ("  - {t_s: 1, thruster: T1}\n", "faults[0].kind", "stop, stuck or degraded"),
        ("  - {t_s: 1, thruster: T1, kind: stop, share: 0.5}\n", "faults[0].share",
         "only with kind: degraded"),
        ("  - {t_s: 1}\n  - {t_s: 50, thruster: T1, kind: stop}\n", "faults[0].t_s",
         "exactly one of"),
        ("  - {t_s: 50, thruster: T1, kind: stop}\n", "faults[0].t_s", "before the run's end"),
        ("  - {t_s: -1, usbl_bias_m: [1, 0, 0]}\n", "faults[0].t_s", ">= 0"),
        ("  - {t_s: 1, usbl_bias_m: [1, 0]}\n", "faults[0].usbl_bias_m", "3 values"),
        ("  - {t_s: 1, usbl_bias_m: [1, 0, 0], dvl_bias_m_s: [1, 0, 0]}\n",
         "faults[0].dvl_bias_m_s", "exactly one of"),
        ("  - {t_s: 1, net_buoyancy_step_pct: 80}\n", "faults[0].net_buoyancy_step_pct", "50"),
        ("  - {t_s: 1, thrusterr: T1}\n", "faults[0].thrusterr", "did you mean 'thruster'"),
    ],
)  # fmt: skip
def test_bad_fault_input_is_one_line_naming_file_and_key(tmp_path, faults, key, expected):
    assert_refused_in_one_line(_scenario(tmp_path, faults), key, expected)


@pytest.mark.slow
def test_the_fault_plants_compiled_grid_equals_its_virtual_machine_grid(tmp_path):
    """The fault input reaches the generated C (a degraded unit, a stopped one and a
    buoyancy step over one period): the same numbers as CasADi's VM (one compile)."""
    from uuv_casadi.codegen.compiler import compiler_available
    from uuv_casadi.simulation.plant_integrator import PlantIntegrator

    if not compiler_available():
        pytest.skip("no C compiler")
    path = _scenario(tmp_path, "  - {t_s: 1, thruster: T2, kind: stop}\n", "")
    plant, name = fault_plant(load_scenario(path))
    n = plant.n_thrusters
    share, gate = np.ones(n), np.ones(n)
    share[4], gate[1] = 0.3, 0.0
    fault = _neutral(n, share, gate, d_b=150.0)
    x, start, end = _state(n, rpm=200.0), np.full(n, 50.0), np.full(n, 120.0)
    grids = [PlantIntegrator(plant, 0.02, compiled, name) for compiled in (True, False)]
    c, vm = (g.advance_grid(x, start, end, np.zeros(3), 0.5, 5, fault) for g in grids)
    assert grids[0].libraries() and not grids[1].libraries()
    np.testing.assert_allclose(c, vm, rtol=1e-12, atol=1e-12)
    healthy = grids[1].advance_grid(x, start, end, np.zeros(3), 0.5, 5, _neutral(n))
    assert np.abs(healthy - vm).max() > 1e-3
