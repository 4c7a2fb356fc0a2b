"""Thruster health onboard (`mission.thruster_health`): the re-allocation over the units
left realises the commanded forces with the failed unit at zero (against numpy's
least squares), the DOFs a failure leaves without authority are the ones the geometry
says, a stopped unit is declared within the detector's stated latency, fault-free runs
raise no alarm and fly bit for bit as without the detector, the paper vehicle losing a
lateral unit backs off and ends in the safe abort, and bad settings are one line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.mission.state_machine import FailureCause
from uuv_casadi.mission.thruster_health import lost_dofs, remaining_allocation
from uuv_casadi.model.thrusters import allocation_matrix, control_layout, thrust_allocation
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario

from .conftest import PAPER, ROOT, VEHICLE_FILE, assert_refused_in_one_line

BLUEROV2 = ROOT / "configs" / "bluerov2_docking.yaml"
FAST = "  plant_execution: casadi\ncontrollers: {qlpv_backend: casadi}\n"


def _scenario(tmp_path: Path, base: Path, body: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(f"schema: 2\nbase: {base}\n{body}")
    return path


def _fly(path: Path, kind: ControllerKind = ControllerKind.PID, seed: int | None = None):
    from uuv_casadi.simulation.mission_loop import run_mission
    from uuv_casadi.simulation.registry import build_controller

    scenario = load_scenario(path)
    return run_mission(scenario, build_controller(scenario, kind), kind, seed=seed)


@pytest.mark.parametrize("model", ["bluerov2_heavy.yaml", "han2025_uuv.yaml"])
def test_the_reallocation_realises_tau_with_the_failed_unit_at_zero(model):
    """For every unit failed in turn: T = P tau has the unit at exactly zero and meets
    tau = B_c T in the controlled rows; it is numpy's minimum-norm least-squares solution
    over the units left (both vehicles' thrusters act on no passive row they could trade
    against); with every unit alive P is the vehicle's own allocation, to the bit."""
    vehicle = load_vehicle(ROOT / "models" / model)
    layout = control_layout(vehicle)
    b_c = allocation_matrix(vehicle.thrusters)[list(layout.controlled)]
    n = b_c.shape[1]
    np.testing.assert_array_equal(
        remaining_allocation(vehicle, [True] * n), thrust_allocation(vehicle)
    )
    tau = np.random.default_rng(3).normal(scale=50.0, size=len(layout.controlled))
    for unit in range(n):
        alive = np.arange(n) != unit
        thrust = remaining_allocation(vehicle, alive) @ tau
        assert thrust[unit] == 0.0
        best = np.linalg.lstsq(b_c[:, alive], tau, rcond=None)[0]
        np.testing.assert_allclose(thrust[alive], best, rtol=0, atol=1e-9 * np.abs(best).max())
        if not lost_dofs(vehicle, alive):
            np.testing.assert_allclose(b_c @ thrust, tau, rtol=0, atol=1e-9 * np.abs(tau).max())


def test_the_dofs_a_failure_leaves_without_authority():
    """The paper vehicle has two stern units on one line (T1, T2: surge), a vertical pair
    (T3, T4: heave and pitch) and a lateral pair (T5, T6: sway and yaw): losing one of a
    pair leaves the pair's two DOFs coupled; the BlueROV2 Heavy's eight units keep all six."""
    paper = load_vehicle(VEHICLE_FILE)
    names = [unit.name for unit in paper.thrusters.units]

    def without(name: str) -> tuple[str, ...]:
        return lost_dofs(paper, [other != name for other in names])

    assert without("T1") == () and without("T2") == ()
    assert without("T3") == without("T4") == ("heave", "pitch")
    assert without("T5") == without("T6") == ("sway", "yaw")
    rov = load_vehicle(ROOT / "models" / "bluerov2_heavy.yaml")
    for unit in range(8):
        assert lost_dofs(rov, np.arange(8) != unit) == ()


@pytest.mark.slow
def test_a_stopped_unit_is_declared_within_the_stated_latency_and_reallocated(tmp_path):
    """BlueROV2 Heavy, PID, T3 stopped at 10 s: declared dead within persistence_s (1 s)
    plus one control period of the fault's tick, the other seven units left, no abort
    (eight units: no DOF lost); nothing else declared (about 3 s)."""
    path = _scenario(
        tmp_path, BLUEROV2,
        f"simulation:\n  duration_s: 16\n{FAST}"
        "faults:\n  - {t_s: 10.0, thruster: T3, kind: stop}\n",
    )  # fmt: skip
    result = _fly(path)
    fired = next(e["t"] for e in result.events if e["kind"] == "fault")
    declared = [e for e in result.events if e["kind"] == "thruster_failed"]
    assert [(e["unit"], e["diagnosis"]) for e in declared] == [("T3", "dead")]
    dt = load_scenario(path).settings.controllers.pid.dt
    assert fired <= declared[0]["t"] <= fired + 1.0 + dt + 1e-9
    (realloc,) = [e for e in result.events if e["kind"] == "reallocated"]
    assert realloc["t"] == declared[0]["t"] and "T3" not in realloc["units"]
    assert len(realloc["units"]) == 7
    assert not [e for e in result.events if e["kind"] == "abort"]
    from uuv_casadi.reporting import mission_metrics

    metrics = mission_metrics(load_scenario(path), result)
    assert metrics["thrusters_declared"] == [
        {"unit": "T3", "t_s": declared[0]["t"], "diagnosis": "dead"}
    ]


@pytest.mark.slow
def test_fault_free_runs_raise_no_alarm_and_fly_as_without_the_detector(tmp_path):
    """Three seeds of a 15 s BlueROV2 PID run, and one whose true rpm lag is 1.5 x
    slower than the model's (the PID's abrupt start): no unit declared; and the run with
    the detector is the run without it, every column but wall time to the bit (about
    8 s)."""
    on = _scenario(tmp_path, BLUEROV2, f"simulation:\n  duration_s: 15\n{FAST}", "on.yaml")
    off = _scenario(tmp_path, on, "controllers:\n  fault_detection: {enabled: false}\n", "off.yaml")
    for seed in (1, 2, 3):
        result = _fly(on, seed=seed)
        assert result.error is None
        assert not [e for e in result.events if e["kind"] in ("thruster_failed", "abort")]
    slow_lag = _scenario(tmp_path, on, "plant:\n  thrusters: {lag_time_scale: 1.5}\n", "lag.yaml")
    assert not [e for e in _fly(slow_lag).events if e["kind"] == "thruster_failed"]
    with_detector, without = result.timeseries(), _fly(off, seed=3).timeseries()
    assert with_detector.keys() == without.keys()
    for name, column in with_detector.items():
        if name.endswith("_ms"):  # wall time
            continue
        np.testing.assert_array_equal(column, without[name], err_msg=name)


@pytest.mark.slow
def test_the_paper_vehicle_losing_a_lateral_unit_backs_off_and_aborts(tmp_path):
    """Paper vehicle, PID, T5 stopped at 4 s: sway and yaw are lost, so the mission backs
    off (ABORT: its reference moves away from the station at a held depth) and ends as
    thruster_failure_abort abort_hold_s later, not in a collision (about 4 s)."""
    path = _scenario(
        tmp_path, PAPER,
        f"simulation:\n  duration_s: 30\n{FAST}mission: {{abort_hold_s: 10}}\n"
        "faults:\n  - {t_s: 4.0, thruster: T5, kind: stop}\n",
    )  # fmt: skip
    result = _fly(path)
    assert result.failure_cause is FailureCause.THRUSTER_FAILURE_ABORT and not result.success
    (abort,) = [e for e in result.events if e["kind"] == "abort"]
    assert abort["unit"] == "T5" and abort["lost_dofs"] == ["sway", "yaw"]
    failed = next(e for e in result.events if e["kind"] == "failed")
    assert failed["cause"] == "thruster_failure_abort"
    assert failed["t"] == pytest.approx(abort["t"] + 10.0, abs=0.11)
    assert not [e for e in result.events if e.get("cause") == "collision"]
    ts = result.timeseries()
    aborting = ts["stage"] == "abort"
    t0 = ts["t"][aborting][0]  # declared as the period's thrusts went out: one tick on
    assert t0 == pytest.approx(abort["t"] + 0.1)
    start = np.array([ts[f"est_{axis}"][aborting][0] for axis in ("x", "y")])
    moved = np.array([ts[f"trk_{axis}"][aborting][-1] for axis in ("x", "y")]) - start
    elapsed = ts["t"][aborting][-1] + 0.1 - t0  # the reference is at t + dt
    speed = load_scenario(path).settings.mission.approach_speed_m_s
    assert np.linalg.norm(moved) == pytest.approx(min(5.0, speed * elapsed), rel=1e-9)
    psi = ts["est_ms_psi"][aborting][0]  # back along the ship's heading, as estimated
    behind = moved @ -np.array([np.cos(psi), np.sin(psi)])  # (the log's is extrapolated)
    assert behind == pytest.approx(np.linalg.norm(moved), rel=1e-4)
    assert ts["trk_z"][aborting].max() <= ts["est_z"][aborting][0] + 1e-9  # no deeper


@pytest.mark.parametrize(
    ("body", "key", "expected"),
    [
        ("{threshold: 0}", "threshold", "expected a fraction of the predicted rpm in (0, 1]"),
        ("{min_thrust: 2}", "min_thrust", "expected a fraction of the thrust limit in (0, 1]"),
        ("{persistence_s: -1}", "persistence_s", "expected a time in (0, 60] s"),
        ("{window: 1}", "window", "unknown"),
    ],
)
def test_bad_fault_detection_settings_are_one_line(tmp_path, body, key, expected):
    path = _scenario(tmp_path, PAPER, f"controllers:\n  fault_detection: {body}\n")
    assert_refused_in_one_line(path, f"controllers.fault_detection.{key}", expected)
