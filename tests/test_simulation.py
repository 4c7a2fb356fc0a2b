"""The docking mission end to end: a short run docks, runs are reproducible, an interrupted
run leaves readable files, and bad input stops before any simulation with one line."""

from __future__ import annotations

import csv
import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from uuv_casadi.fieldlog.reader import read_inputs
from uuv_casadi.fieldlog.recorder import mcap_available
from uuv_casadi.reporting import run_to_dir
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import PAPER, scenario_variant, short_paper_scenario


@pytest.fixture(scope="module")
def short_scenario():
    return short_paper_scenario()


pytestmark = pytest.mark.slow


def test_short_mission_docks(short_scenario):
    result = run_mission(short_scenario, build_controller(short_scenario, "qlpv_mpc"), "qlpv_mpc")
    assert result.success, (result.failure_cause, result.events[-3:])
    kinds = [e["kind"] for e in result.events]
    assert kinds[0] == "stage_change" and result.events[0]["to"] == "approach"
    assert "press_down" in kinds and kinds[-1] == "docked"
    last = result.rows[-1]
    assert abs(last["rel_x_m"]) < 0.5 and abs(last["rel_y_m"]) < 0.5
    assert result.solver_failures == 0
    assert max(row["constraint_violation"] for row in result.rows) < 1e-6  # hard limits hold
    phases = {row["phase"] for row in result.rows}
    assert phases == {"long", "short"}


def test_runs_are_reproducible_from_the_seed(short_scenario):
    scenario = dataclasses.replace(
        short_scenario,
        settings=dataclasses.replace(
            short_scenario.settings,
            simulation=dataclasses.replace(short_scenario.settings.simulation, duration_s=8.0),
        ),
    )
    runs = [
        run_mission(scenario, build_controller(scenario, "pid"), "pid", seed=s) for s in (3, 3, 4)
    ]
    a, b, c = (np.array([row["y"] for row in r.rows]) for r in runs)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_interrupted_run_keeps_readable_files(short_scenario, tmp_path, monkeypatch):
    import uuv_casadi.reporting as runner

    real = runner.build_controller

    def flaky(scenario, kind, execution=None):
        controller = real(scenario, kind, execution)
        step, calls = controller.step, [0]

        def interrupting(*args, **kwargs):
            calls[0] += 1
            if calls[0] > 50:
                raise KeyboardInterrupt
            return step(*args, **kwargs)

        controller.step = interrupting
        return controller

    monkeypatch.setattr(runner, "build_controller", flaky)
    result, metrics = run_to_dir(short_scenario, "pid", tmp_path, progress=False, plots=False)
    assert result.interrupted and metrics["interrupted"]
    rows = list(csv.DictReader((tmp_path / "timeseries.csv").open()))
    assert len(rows) == 50 and float(rows[-1]["t"]) > 0
    assert json.loads((tmp_path / "metrics.json").read_text())["failure_cause"] == "interrupted"
    if mcap_available():  # the log too: finished, its 50 steps in it
        inputs = read_inputs(tmp_path / "run.mcap")
        assert not inputs.warnings and len(inputs.solver_ok) == 50


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", *args], capture_output=True, text=True, check=False
    )


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["simulation"]["mothership_motion"]["prescribed"].update(z="12 - sin(t"),
         r"mothership_motion\.prescribed\.z"),
        (lambda d: d["simulation"]["mothership_motion"]["prescribed"].update(x="__import__('os')"),
         r"mothership_motion\.prescribed\.x: .*not allowed"),
        (lambda d: d["mpc"]["phases"].update(medium=d["mpc"]["phases"]["short"]),
         r"mpc\.phases\.medium: unknown key \(expected one of 'long', 'short'\)"),
        (lambda d: d["mpc"]["phases"]["short"].update(dt=0.0),
         r"mpc\.phases\.short\.dt: expected dt > 0"),
        (lambda d: d["mpc"]["phases"]["short"].update(moves=61),
         r"moves: expected 1 <= Nc <= Np"),
        (lambda d: d["controllers"].update(default="lqr"),
         r"controllers\.default: expected one of"),
        (lambda d: d["controllers"].update(qlpv_backend="fortran"),
         r"controllers\.qlpv_backend: expected one of 'casadi', 'c'"),
        (lambda d: d["mpc"]["phases"]["long"]["constraints"].update(cone_half_angle_deg=95),
         r"mpc\.phases\.long\.constraints\.cone_half_angle_deg: expected an angle"),
        (lambda d: d["simulation"].update(duration_s=-5), r"simulation\.duration_s"),
    ],
)  # fmt: skip
def test_bad_scenario_is_one_line_before_any_simulation(tmp_path, edit, message):
    proc = _cli(
        "run", str(scenario_variant(tmp_path, edit)), "--out", str(tmp_path / "out"), "--quiet"
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    import re

    assert re.search(message, lines[0]), lines[0]
    assert not (tmp_path / "out").exists()


def test_unknown_controller_is_one_line(tmp_path):
    proc = _cli("run", str(PAPER), "--controller", "lqr", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "unknown controller 'lqr'" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_unknown_bench_backend_is_one_line():
    proc = _cli("bench", str(PAPER), "--backend", "gpu")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "--backend: expected one of c, casadi, ipopt or all, got 'gpu'" in proc.stderr


def test_run_exit_code_says_whether_the_mission_docked(tmp_path):
    """`run` exits 0 only when the mission docks (printing the docking event's time) and 3
    when it does not (here: 20 s of simulation, far too short to dock)."""

    def short(data):
        data["simulation"]["duration_s"] = 20.0
        data["controllers"]["default"] = "pid"

    path = scenario_variant(tmp_path, short)
    proc = _cli("run", str(path), "--out", str(tmp_path / "o"), "--quiet")
    assert proc.returncode == 3, proc.stderr
    assert proc.stdout.startswith("pid: not docked (not_docked) after ")
    assert (tmp_path / "o" / "metrics.json").is_file()  # the files are written all the same


def test_a_start_below_the_transponder_climbs_into_coverage(short_scenario):
    """The UUV starts 3 m below the mother ship's USBL transponder (no acoustic fix, no
    camera view): it enters ACQUIRE, climbs, gets its first fix once above the transponder
    and goes on with the mission instead of failing with guidance_lost after 20 s."""
    sim = short_scenario.settings.simulation
    start = dataclasses.replace(sim.uuv_start, position_m=(0.0, 0.0, 14.9))  # ship at ~13 m
    mission = dataclasses.replace(short_scenario.settings.mission, guidance_loss_limit_s=20.0)
    scenario = dataclasses.replace(
        short_scenario,
        settings=dataclasses.replace(
            short_scenario.settings,
            simulation=dataclasses.replace(sim, uuv_start=start, duration_s=60.0),
            mission=mission,
        ),
    )
    result = run_mission(scenario, build_controller(scenario, "qlpv_mpc"), "qlpv_mpc")
    changes = [(e["t"], e["to"], e["reason"]) for e in result.events if e["kind"] == "stage_change"]
    assert changes[0][1:] == ("acquire", "no_fix") and changes[0][0] == pytest.approx(2.0, abs=0.3)
    acquired = next(c for c in changes if c[2] == "fix_acquired")
    assert acquired[1] == "long_range" and acquired[0] < 30.0
    assert result.failure_cause != "guidance_lost"
    ts = result.timeseries()
    before = ts["t"] < acquired[0]
    assert np.all(np.diff(ts["z"][before][10:]) < 0.01)  # rising (depth decreasing) meanwhile
    assert ts["z"][before][-1] < 14.9 - 1.0


def _outage_scenario(short_scenario, acquire_limit_s: float):
    """The short scenario with the camera blind and no USBL fix from 5 s to 40 s."""
    settings = short_scenario.settings
    sensors = dataclasses.replace(
        settings.sensors,
        usbl=dataclasses.replace(settings.sensors.usbl, outages_s=((5.0, 40.0),), dropout_prob=0),
        optical=dataclasses.replace(settings.sensors.optical, max_range_m=0.01),
    )
    mission = dataclasses.replace(
        settings.mission, guidance_loss_limit_s=20.0, acquire_limit_s=acquire_limit_s
    )
    sim = dataclasses.replace(settings.simulation, duration_s=55.0)
    changed = dataclasses.replace(settings, sensors=sensors, mission=mission, simulation=sim)
    return dataclasses.replace(short_scenario, settings=changed)


def test_an_acoustic_outage_longer_than_the_loss_limit_is_searched_out(short_scenario):
    """35 s without a fix (the loss limit is 20 s): ACQUIRE at ~25 s, tracking the ship's
    extrapolated estimate from above, LONG_RANGE again at the first fix after the outage;
    with a 3 s acquire limit the same outage ends the mission with guidance_lost."""
    scenario = _outage_scenario(short_scenario, acquire_limit_s=60.0)
    result = run_mission(scenario, build_controller(scenario, "qlpv_mpc"), "qlpv_mpc")
    changes = [(e["t"], e["to"], e["reason"]) for e in result.events if e["kind"] == "stage_change"]
    assert [c[1:] for c in changes] == [("acquire", "fix_lost"), ("long_range", "fix_acquired")]
    assert changes[0][0] == pytest.approx(25.0, abs=1.1)  # the last fix at 4-5 s, plus 20 s
    assert 40.0 <= changes[1][0] < 42.0
    assert result.failure_cause == "not_docked"  # the run's end, not a lost mission
    ts = result.timeseries()
    searching = (ts["t"] > changes[0][0]) & (ts["t"] < changes[1][0])
    assert np.all(ts["z"][searching] < ts["ms_z"][searching] - 1.0)  # well above the ship
    strict = _outage_scenario(short_scenario, acquire_limit_s=3.0)
    failed = run_mission(strict, build_controller(strict, "qlpv_mpc"), "qlpv_mpc")
    assert failed.failure_cause == "guidance_lost"
    assert failed.events[-1]["t"] == pytest.approx(changes[0][0] + 3.0, abs=0.3)


@pytest.mark.parametrize("frame", ["ground", "water"])
def test_a_start_velocity_is_over_ground_or_through_the_water(short_scenario, frame):
    """velocity_frame "water" with zero velocity starts drifting with the current: the first
    row's body velocity is the current rotated into the body (a 0.5 kn current towards
    45 deg, heading 30 deg); "ground" starts at the given ground velocity."""
    import math

    from uuv_casadi.scenario.settings import InitialPose, VelocityFrame

    sim = short_scenario.settings.simulation
    given = (0.3, 0.0, 0.0) if frame == "ground" else (0.0, 0.0, 0.0)
    start = InitialPose((5.0, 5.0, 8.6), 30.0, given, VelocityFrame(frame))
    scenario = dataclasses.replace(
        short_scenario,
        settings=dataclasses.replace(
            short_scenario.settings,
            simulation=dataclasses.replace(sim, uuv_start=start, duration_s=1.0),
        ),
    )
    row = run_mission(scenario, build_controller(scenario, "pid"), "pid").rows[0]
    current = sim.current.velocity_ned()
    assert np.linalg.norm(current) > 0.2  # the paper's 0.5 kn
    psi = math.radians(30.0)
    body = [math.cos(psi) * current[0] + math.sin(psi) * current[1],
            -math.sin(psi) * current[0] + math.cos(psi) * current[1], 0.0]  # fmt: skip
    want = given if frame == "ground" else body
    np.testing.assert_allclose([row["u"], row["v"], row["w"]], want, atol=1e-12)


def test_an_absurd_start_velocity_is_rejected(tmp_path):
    path = scenario_variant(
        tmp_path, lambda d: d["simulation"]["uuv_start"].update(velocity_m_s=[50.0, 0, 0])
    )
    proc = _cli("check", str(path))
    assert proc.returncode == 2 and "uuv_start.velocity_m_s" in proc.stderr
