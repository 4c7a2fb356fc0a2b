"""Attitude as a failure cause: a run whose true |roll| or |pitch| passes the mission's
`attitude_limit_deg` ends as `capsized` at that time (metrics, events, exit 3, campaign
and suite tables), and a run within the limit is the same run bit for bit."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from uuv_casadi.campaign.suite import suite_table
from uuv_casadi.campaign.summary import summarise
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.errors import ConfigError
from uuv_casadi.mission.state_machine import FailureCause
from uuv_casadi.model.layout import NAVIGATION
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.capsize import AttitudeWatch
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import ROOT

SIX = ROOT / "models" / "bluerov2.yaml"
SIX_DOCKING = ROOT / "configs" / "bluerov2_six_thrusters.yaml"
STATION = ROOT / "models" / "bluerov2_station.yaml"


def _states(phi_deg, theta_deg) -> np.ndarray:
    """NAVIGATION states [eta; nu] with these roll and pitch angles [deg], one per column."""
    x = np.zeros((12, len(phi_deg)))
    x[NAVIGATION.index(("phi",))] = np.radians(phi_deg)
    x[NAVIGATION.index(("theta",))] = np.radians(theta_deg)
    return x


def test_the_watch_names_the_first_sample_past_the_limit():
    watch = AttitudeWatch(NAVIGATION, 60.0)
    times = np.array([0.0, 0.1, 0.2, 0.3])
    assert watch.first(times, _states([0, 59.9, -59.9, 360 + 30], [0, 0, 59.9, -59.9])) is None
    found = watch.first(times, _states([0, 10, 20, 70], [0, 0, -61, 0]))
    assert (found.t, found.axis, found.limit_deg) == (0.2, "pitch", 60.0)
    assert found.angle_deg == pytest.approx(-61.0, abs=1e-12)
    rolled = watch.first(times, _states([0, 200, 0, 0], [0, 0, 0, 0]))  # wrapped: -160
    assert rolled.t == 0.1 and rolled.angle_deg == pytest.approx(-160.0, abs=1e-9)
    assert watch.first(times[:1], _states([math.nan], [math.nan])) is None  # diverged
    assert rolled.event() == {
        "t": 0.1, "kind": "capsized", "axis": "roll",
        "angle_deg": rolled.angle_deg, "limit_deg": 60.0,
    }  # fmt: skip


def _tippy(tmp_path, limit_deg: float | None = None):
    """The six-thruster BlueROV2 with its CG 8 mm below the CB instead of 20 mm (a
    restoring moment of 0.90 N m, not 2.26), 12 m behind its station with no approach
    governor: the PID drives it at full thrust and it rolls over within seconds."""
    text = SIX.read_text()
    stated = "cg_m: [0.0, 0.0, 0.02]"
    assert stated in text
    (tmp_path / "tippy.yaml").write_text(text.replace(stated, "cg_m: [0.0, 0.0, 0.008]"))
    limit = "" if limit_deg is None else f"\n  attitude_limit_deg: {limit_deg}"
    path = tmp_path / f"tippy_{limit_deg}.yaml"
    path.write_text(
        f"base: {SIX_DOCKING}\nvehicle: tippy.yaml\nmothership: {STATION}\n"
        "simulation:\n  duration_s: 30.0\n"
        "  uuv_start: {position_m: [-12.0, 0.0, 2.0], heading_deg: 0.0}\n"
        f"mission:\n  approach_speed_m_s: null{limit}\n"
    )
    return path


def _fly(path):
    scenario = load_scenario(path)
    kind = ControllerKind.PID
    return scenario, run_mission(scenario, build_controller(scenario, kind), kind)


def test_a_vehicle_that_rolls_over_in_flight_ends_capsized_at_that_time(tmp_path):
    """The load check passes (its steady speeds have an equilibrium, a step's top speed is
    a warning); the flight rolls over. The truth is the same flight with the limit at
    89 deg: the capsized run is its prefix bit for bit (the watch changes nothing), its
    logged roll is within 60 deg before the capsize time, and the first logged step past
    60 deg comes no earlier."""
    scenario, result = _fly(_tippy(tmp_path))
    assert any("may pitch over" in w for w in scenario.warnings)
    assert result.failure_cause is FailureCause.CAPSIZED and not result.success
    event = result.events[-1]
    assert event["kind"] == "capsized" and event["limit_deg"] == 60.0
    assert abs(event["angle_deg"]) > 60.0 and event["axis"] in ("roll", "pitch")
    _, wider = _fly(_tippy(tmp_path, 89.0))
    assert wider.failure_cause is FailureCause.CAPSIZED and wider.events[-1]["t"] > event["t"]
    ts, truth = result.timeseries(), wider.timeseries()
    n = len(ts["t"])
    for name in ("t", "x", "y", "z", "phi", "theta", "psi"):
        np.testing.assert_array_equal(ts[name], truth[name][:n])
    angle = np.degrees(np.maximum(np.abs(truth["phi"]), np.abs(truth["theta"])))
    before = truth["t"] < event["t"]
    assert angle[before].max() <= 60.0
    first_logged = truth["t"][np.flatnonzero(angle > 60.0)[0]]
    assert event["t"] <= first_logged
    assert 0.5 < event["t"] < 10.0  # within seconds of full thrust, long before a timeout
    assert ts["t"][-1] <= event["t"] < ts["t"][-1] + scenario.settings.controllers.pid.dt + 1e-9


def test_run_exits_3_with_capsized_in_metrics_and_events(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "run", str(_tippy(tmp_path)),
         "--controller", "pid", "--out", str(out), "--quiet", "--no-mcap"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 3, proc.stderr
    assert "pid: not docked (capsized: roll -6" in proc.stdout and ", past 60)" in proc.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] is False and metrics["failure_cause"] == "capsized"
    (event,) = [e for e in json.loads((out / "events.json").read_text()) if e["kind"] == "capsized"]
    assert abs(event["angle_deg"]) > event["limit_deg"] == 60.0 and event["t"] > 0


def test_the_scenario_sets_the_limit(tmp_path):
    """The shipped six-thruster BlueROV2 flies within a few degrees (no capsize at the
    default 60); at a 2 deg limit the same flight ends as capsized when it passes 2 deg."""
    path = tmp_path / "strict.yaml"
    path.write_text(
        f"base: {SIX_DOCKING}\nvehicle: {SIX}\nmothership: {STATION}\n"
        "simulation: {duration_s: 20.0}\nmission: {attitude_limit_deg: 2.0}\n"
    )
    _, strict = _fly(path)
    event = strict.events[-1]
    assert strict.failure_cause is FailureCause.CAPSIZED and event["kind"] == "capsized"
    assert 2.0 < abs(event["angle_deg"]) < 10.0
    ts = strict.timeseries()
    angles = np.degrees(np.maximum(np.abs(ts["phi"]), np.abs(ts["theta"])))
    assert angles.max() <= 2.0


@pytest.mark.parametrize("limit", [0.0, -5.0, 90.0, 120.0])
def test_an_attitude_limit_outside_0_to_90_deg_is_refused(tmp_path, limit):
    path = tmp_path / "bad.yaml"
    path.write_text(
        f"base: {SIX_DOCKING}\nvehicle: {SIX}\nmothership: {STATION}\n"
        f"mission: {{attitude_limit_deg: {limit}}}\n"
    )
    with pytest.raises(ConfigError, match=r"mission.attitude_limit_deg: expected an angle in"):
        load_scenario(path)


def test_campaign_and_suite_tables_count_capsized():
    rows = [
        {"controller": "pid", "trial": 0, "success": False, "failure_cause": "capsized",
         "scenario": "tippy", "seed": 1},
        {"controller": "pid", "trial": 1, "success": True, "failure_cause": None,
         "scenario": "tippy", "seed": 2, "docking_time_s": 40.0},
    ]  # fmt: skip
    summary = summarise(rows, ["pid"], paper_reference=False)
    assert summary["controllers"]["pid"]["failures_by_cause"] == {"capsized": 1}
    _, cells = suite_table(rows)
    assert cells[0][1] == "1/2" and cells[0][-1] == "seed 1: capsized"
