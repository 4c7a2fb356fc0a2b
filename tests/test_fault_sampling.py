"""Thruster failures as a campaign axis (``campaign: thruster_failure:``) and faults timed
from the switch to the close-range phase (``faults: - {since: short}``): the draws are
reproducible per trial seed, within their ranges, independent of the other axes; the trial
flies its drawn fault; a relative fault fires at the first control tick at or after the
switch + t_s (in the timeline and in a closed-loop run); bad input is one line naming
file and key."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.campaign.trials import FAILURE_COLUMNS, replay_scenario, trial_parameters
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.model.layout import plant_layout
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.faults import FaultConfig, FaultKind, FaultSince
from uuv_casadi.simulation.faults import FaultTimeline, fault_record

from .conftest import ROOT, assert_refused_in_one_line

BLUEROV2 = ROOT / "configs" / "bluerov2_docking.yaml"
UNITS = tuple(f"T{i}" for i in range(1, 9))


def _campaign(tmp_path: Path, failure: str, extra: str = "", name: str = "c.yaml") -> Path:
    path = tmp_path / name
    path.write_text(
        f"schema: 2\nbase: {BLUEROV2}\n{extra}campaign:\n  seed: 7\n  trials: 4\n"
        f"  thruster_failure: {failure}\n"
    )
    return path


def test_the_draws_are_reproducible_within_range_and_leave_the_other_axes(tmp_path):
    scenario = load_scenario(
        _campaign(tmp_path, "{kind: stop, units: [T2, T5, T7], since: short, t_s: [10, 20]}")
    )
    campaign = scenario.settings.campaign
    rows = [trial_parameters(campaign, i, UNITS) for i in range(40)]
    assert rows == [trial_parameters(campaign, i, UNITS) for i in range(40)]
    assert {r["fault_unit"] for r in rows} == {"T2", "T5", "T7"}
    times = np.array([r["fault_t_s"] for r in rows])
    assert np.all((times >= 10) & (times <= 20)) and np.ptp(times) > 5
    assert {(r["fault_kind"], r["fault_since"], r["fault_share"]) for r in rows} == {
        ("stop", "short", None)
    }
    base = load_scenario(BLUEROV2).settings.campaign
    without = trial_parameters(base, 3, UNITS)
    drawn = trial_parameters(replace(base, thruster_failure=campaign.thruster_failure), 3, UNITS)
    assert {k: v for k, v in drawn.items() if k not in FAILURE_COLUMNS} == without
    header = trial_parameters(campaign, 0)
    assert set(FAILURE_COLUMNS) <= set(header)  # the header's columns without the names


def test_campaign_json_records_the_failure_sampling(tmp_path):
    """campaign.json's ``campaign`` (`runner.run_campaign`) holds the enums' values."""
    import dataclasses
    import json

    from uuv_casadi.campaign.runner import _enum_value

    scenario = load_scenario(_campaign(tmp_path, "{kind: stuck, since: short, t_s: [1, 2]}"))
    text = json.dumps(dataclasses.asdict(scenario.settings.campaign), default=_enum_value)
    recorded = json.loads(text)["thruster_failure"]
    assert recorded == {
        "t_s": [1.0, 2.0], "kind": "stuck", "units": "all", "since": "short", "share": None
    }  # fmt: skip


def test_a_trial_flies_its_drawn_fault(tmp_path):
    path = _campaign(
        tmp_path, "{kind: degraded, share: [0.2, 0.4], since: start, t_s: [5, 6]}", name="d.yaml"
    )
    scenario = load_scenario(path)
    for index in range(3):
        trial, _ = replay_scenario(scenario, index)
        params = trial_parameters(scenario.settings.campaign, index, UNITS)
        assert trial.settings.faults == (
            FaultConfig(
                t_s=params["fault_t_s"], thruster=params["fault_unit"], kind=FaultKind.DEGRADED,
                share=params["fault_share"], since=FaultSince.START,
            ),
        )  # fmt: skip
        assert 0.2 <= params["fault_share"] <= 0.4 and params["fault_unit"] in UNITS


def test_a_fault_since_the_phase_switch_fires_at_the_first_tick_after_it():
    scenario = load_scenario(BLUEROV2)
    faults = (
        FaultConfig(t_s=3.0, thruster="T4", kind=FaultKind.STOP, since=FaultSince.SHORT),
        FaultConfig(t_s=10.0, usbl_bias_m=(1.0, 0.0, 0.0)),
    )
    settings = replace(scenario.settings, faults=faults)
    timeline = FaultTimeline(replace(scenario, settings=settings), plant_layout(8))
    x = np.ones(12 + 16)
    dt, switch, fired = 0.1, None, {}
    for k in range(200):
        t = round(k * dt, 10)
        if switch is None and t >= 7.25:  # the tick the mission switched at
            switch = t
        if timeline.due(t, switch):
            x = timeline.fire(t, x, switch)
            fired.update({e["fault"]: e for e in timeline.events})
    assert switch == pytest.approx(7.3)
    stop = fired["thruster_stop"]
    assert stop["t"] == pytest.approx(10.3) and stop["since"] == "short"
    assert stop["switch_s"] == pytest.approx(7.3) and x[12 + 3] == 0.0 and x[12] == 1.0
    assert fired["usbl_bias_m"]["t"] == pytest.approx(10.0)
    rows = fault_record(faults, timeline.events)
    assert rows[0]["since"] == "short" and rows[0]["fired_s"] == pytest.approx(10.3)
    never = FaultTimeline(replace(scenario, settings=settings), plant_layout(8))
    assert not any(never.due(k * dt, None) for k in range(99))  # no switch: only the bias


@pytest.mark.slow
def test_a_run_fires_the_relative_fault_after_the_switch(tmp_path):
    """BlueROV2 Heavy, PID, 30 s (the close-range phase from about 21 s): T1 stopped 2 s
    after the switch fires at the first control tick at or after it (about 2 s wall)."""
    from uuv_casadi.simulation.mission_loop import run_mission
    from uuv_casadi.simulation.registry import build_controller

    path = tmp_path / "r.yaml"
    path.write_text(
        f"schema: 2\nbase: {BLUEROV2}\nsimulation: {{duration_s: 30, plant_execution: casadi}}\n"
        "faults:\n  - {t_s: 2.0, since: short, thruster: T1, kind: stop}\n"
    )
    scenario = load_scenario(path)
    result = run_mission(
        scenario, build_controller(scenario, ControllerKind.PID), ControllerKind.PID
    )
    switch = result.phase_switch_time_s
    assert switch is not None and switch < 25
    (event,) = [e for e in result.events if e["kind"] == "fault"]
    t = result.timeseries()["t"]
    assert event["t"] == t[t >= switch + 2.0 - 1e-9][0] and event["switch_s"] == switch
    thrust = result.timeseries()["T1"]
    assert np.all(thrust[t >= event["t"]] == 0.0) and np.abs(thrust[t < event["t"]]).max() > 0


@pytest.mark.parametrize(
    ("failure", "key", "expected"),
    [
        ("{kind: stop, units: [T1, T9], t_s: [0, 10]}", "campaign.thruster_failure.units[1]",
         "no such thruster"),
        ("{kind: explode, t_s: [0, 10]}", "campaign.thruster_failure.kind", "'stop'"),
        ("{kind: stop, t_s: [-1, 10]}", "campaign.thruster_failure.t_s", "0 <= lo"),
        ("{kind: stop, since: foo, t_s: [0, 10]}", "campaign.thruster_failure.since", "'short'"),
        ("{kind: stop, t_s: [0, 900]}", "campaign.thruster_failure.t_s", "before the run's end"),
        ("{kind: degraded, t_s: [0, 10]}", "campaign.thruster_failure.share", "with degraded"),
        ("{kind: stop, units: nine, t_s: [0, 10]}", "campaign.thruster_failure.units", "all"),
    ],
)  # fmt: skip
def test_bad_thruster_failure_is_one_line(tmp_path, failure, key, expected):
    assert_refused_in_one_line(_campaign(tmp_path, failure), key, expected)


def test_a_bad_since_in_faults_is_one_line(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_text(
        f"schema: 2\nbase: {BLUEROV2}\nfaults:\n"
        "  - {t_s: 1, since: foo, thruster: T1, kind: stop}\n"
    )
    assert_refused_in_one_line(path, "faults[0].since", "'short'")
