"""Thruster saturation in metrics.json, the campaign's trials and tables, and the suite's:
the time each unit's command is at its limit and the peak share of its limit it delivered,
against commands whose time at the limit is known by construction, and against a run's
timeseries.csv recomputed with numpy from the vehicle file's geometry."""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pytest
import yaml

from uuv_casadi.campaign.suite import suite_table
from uuv_casadi.campaign.summary import summarise, summary_tables
from uuv_casadi.campaign.trials import RESULT_FIELDS, fly
from uuv_casadi.formulation.solvers import Execution
from uuv_casadi.metrics.docking import AT_LIMIT, saturation_metrics
from uuv_casadi.mission.thruster_health import remaining_allocation
from uuv_casadi.model.thrusters import allocation_matrix, control_layout
from uuv_casadi.reporting import run_to_dir, thruster_saturation

from .conftest import VEHICLE_FILE

UPPER, LOWER = np.array([50.0, 60.0]), np.array([-40.0, -60.0])


def _short(scenario, duration_s: float = 12.0):
    """The first `duration_s` of the paper mission, the plant in CasADi (nothing to compile)."""
    sim = dataclasses.replace(scenario.settings.simulation, duration_s=duration_s)
    controllers = dataclasses.replace(scenario.settings.controllers, qlpv_backend=Execution.CASADI)
    settings = dataclasses.replace(scenario.settings, simulation=sim, controllers=controllers)
    return dataclasses.replace(scenario, settings=settings)


def test_a_held_command_counts_the_time_it_holds_the_limit():
    """Commands held from their sample to the next (uneven spacing): unit 0 sits at its
    forward limit over [0.5, 1.2) (0.7 s) and beyond its reverse limit over [2.0, 3.5)
    (1.5 s); unit 1 at its reverse limit over [1.0, 2.0) (1.0 s). Any unit: [0.5, 3.5). A
    share is of the limit of the thrust's sign: unit 0's peak is its -38 N of 40."""
    t = np.array([0.0, 0.5, 1.0, 1.2, 2.0, 3.5, 4.0])
    commanded = np.array([
        [10.0, 0.0], [50.0, 0.0], [55.0, -60.0], [0.0, -60.0],
        [-45.0, 0.0], [-39.0, 20.0], [50.0, 60.0],  # the last sample holds for no time
    ])  # fmt: skip
    delivered = np.array([
        [0.0, 0.0], [20.0, 0.0], [45.0, -30.0], [30.0, -54.0],
        [-10.0, -20.0], [-38.0, 10.0], [10.0, 30.0],
    ])  # fmt: skip
    got = saturation_metrics(t, commanded, delivered, LOWER, UPPER, ["port", "stbd"])
    assert got["thrusters"]["port"]["time_at_limit_s"] == pytest.approx(0.7 + 1.5, abs=1e-12)
    assert got["thrusters"]["stbd"]["time_at_limit_s"] == pytest.approx(1.0, abs=1e-12)
    assert got["saturated_s"] == pytest.approx(3.0, abs=1e-12)  # the union, not the sum
    assert got["thrusters"]["port"]["peak_share"] == pytest.approx(38.0 / 40.0, rel=1e-12)
    assert got["thrusters"]["stbd"]["peak_share"] == pytest.approx(54.0 / 60.0, rel=1e-12)
    assert got["peak_thrust_share"] == pytest.approx(0.95, rel=1e-12)
    assert list(got["thrusters"]) == ["port", "stbd"]


def test_a_ramp_is_at_its_limits_for_the_time_the_line_says():
    """A command ramping from -100 to 100 N over 10 s is beyond +50 N for 2.5 s and below
    -40 N for 3 s; held on a 1 ms grid the count is within one sample of that."""
    t = np.arange(0.0, 10.0 + 5e-4, 1e-3)
    ramp = 20.0 * (t - 5.0)
    commanded = np.column_stack([ramp, np.zeros_like(t)])
    got = saturation_metrics(t, commanded, np.clip(commanded, LOWER, UPPER), LOWER, UPPER, "ab")
    assert got["thrusters"]["a"]["time_at_limit_s"] == pytest.approx(5.5, abs=1.5e-3)
    assert got["thrusters"]["b"]["time_at_limit_s"] == 0.0
    assert got["thrusters"]["a"]["peak_share"] == pytest.approx(1.0, rel=1e-12)
    assert got["thrusters"]["b"]["peak_share"] == 0.0


def test_the_limit_is_relative_and_nan_counts_as_neither():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    near, far = 50.0 * (1.0 - 0.1 * AT_LIMIT), 50.0 * (1.0 - 10.0 * AT_LIMIT)
    commanded = np.array([[near, 0.0], [far, 0.0], [np.nan, np.nan], [-40.0, 0.0], [0.0, 0.0]])
    delivered = np.array([[np.nan, np.nan], [1.0, 0.0], [np.nan, np.nan], [-20.0, 0.0], [0, 0]])
    got = saturation_metrics(t, commanded, delivered, LOWER, UPPER, ["a", "b"])
    assert got["thrusters"]["a"]["time_at_limit_s"] == 2.0  # t = 0 and t = 3
    assert got["thrusters"]["a"]["peak_share"] == pytest.approx(0.5)
    nothing = saturation_metrics(t, commanded, np.full((5, 2), np.nan), LOWER, UPPER, "ab")
    assert nothing["peak_thrust_share"] is None and nothing["thrusters"]["b"]["peak_share"] is None
    json.dumps(nothing, allow_nan=False)


def _allocation(vehicle_file) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Names, thrusts per commanded force (surge, sway, heave, pitch, yaw) and limits of the
    paper vehicle, from its file: B's columns are [d; r x d], roll passive and untouched by
    its thrusters, so P is the pseudo-inverse of B's other rows."""
    data = yaml.safe_load(vehicle_file.read_text())["thrusters"]
    names = [u["name"] for u in data["units"]]
    b = np.array([
        np.concatenate([u["direction"], np.cross(u["position_m"], u["direction"])])
        for u in data["units"]
    ]).T  # fmt: skip
    assert np.allclose(b[3], 0.0)
    limit = np.full(len(names), float(data["max_thrust_N"]))
    return names, np.linalg.pinv(b[[0, 1, 2, 4, 5]]), -limit, limit


def test_a_runs_metrics_are_its_timeseries_recomputed(scenario, tmp_path):
    """The PID's first 12 s of the paper mission (it drives the vertical and lateral
    tunnels to their limits): metrics.json's saturation equals the figures computed with
    numpy from timeseries.csv (9 significant digits) and the vehicle file."""
    _, metrics = run_to_dir(
        _short(scenario), "pid", tmp_path, progress=False, plots=False, record=False
    )
    with (tmp_path / "timeseries.csv").open() as file:
        rows = list(csv.DictReader(file))
    names, pinv, lower, upper = _allocation(VEHICLE_FILE)
    column = lambda name: np.array([float(r[name]) for r in rows])  # noqa: E731
    t = column("t")
    tau = np.column_stack([column(n) for n in ("tau_u", "tau_v", "tau_w", "tau_q", "tau_r")])
    commanded = tau @ pinv.T
    delivered = np.column_stack([column(n) for n in names])
    held = np.diff(t, append=t[-1])
    at = (commanded >= upper * (1 - 1e-6)) | (commanded <= lower * (1 - 1e-6))
    share = np.abs(delivered) / upper
    saved = json.loads((tmp_path / "metrics.json").read_text())["saturation"]
    assert saved == metrics["saturation"]
    assert list(saved["thrusters"]) == names
    for i, name in enumerate(names):
        unit = saved["thrusters"][name]
        assert unit["time_at_limit_s"] == pytest.approx(held[at[:, i]].sum(), abs=1e-9)
        assert unit["peak_share"] == pytest.approx(share[:, i].max(), rel=1e-8)
    assert saved["saturated_s"] == pytest.approx(held[at.any(axis=1)].sum(), abs=1e-9)
    assert saved["saturated_s"] > 1.0  # the case is one that saturates
    assert saved["peak_thrust_share"] == pytest.approx(share.max(), rel=1e-8)


def test_trials_and_the_tables_carry_the_saturation(scenario):
    """A flight's trial row has the metrics' two figures; the campaign summary and the
    suite table show them."""
    row = fly(_short(scenario), "pid", 0)
    assert {"saturated_s", "peak_thrust_share"} <= set(RESULT_FIELDS)
    assert row["saturated_s"] > 1.0 and 0.0 < row["peak_thrust_share"] <= 1.05
    rows = [{**row, "trial": k, "controller": "pid", "saturated_s": s} for k, s in
            enumerate((1.0, 3.0, 2.0))]  # fmt: skip
    summary = summarise(rows, ["pid"], paper_reference=False)
    assert summary["controllers"]["pid"]["saturation"]["saturated_s"]["max"] == 3.0
    (_, cells), _ = summary_tables(summary)
    line = next(c for c in cells if c[0].startswith("time at a thrust limit [s]"))
    assert line[1] == "2 / 2.9 / 3"
    assert any(c[0].startswith("peak thrust / limit") for c in cells)
    suite = [{**r, "scenario": "paper", "title": "paper", "seed": r["trial"]} for r in rows]
    header, (cells,) = suite_table(suite)
    assert cells[header.index("at thrust limit [s]")] == "3.0"
    assert cells[header.index("peak thrust/limit")] == f"{row['peak_thrust_share']:.2f}"


def test_after_a_declared_failure_the_commanded_thrust_is_over_the_units_left(scenario):
    """A command that puts unit k at its forward limit under the nominal allocation, held
    over [0, 3] s in 1 s samples, with k declared failed at t = 2 s: from that tick the
    simulation allocates over the units left (k's row zero), so k's command is at its limit
    for 2 s, not 3, and what the others are commanded still produces the command's forces
    (B over the units left times it equals tau: the command is in their range)."""
    names, pinv, _, upper = _allocation(VEHICLE_FILE)
    k = 0
    tau = pinv[k] * upper[k] / (pinv[k] @ pinv[k])  # nominal: unit k exactly at its limit
    t = np.array([0.0, 1.0, 2.0, 3.0])
    inputs = control_layout(scenario.vehicle).input_names
    ts = {"t": t} | {name: np.full(4, tau[i]) for i, name in enumerate(inputs)}
    ts |= {name: np.zeros(4) for name in names}
    event = {"kind": "thruster_failed", "unit": names[k], "t": 2.0}
    before = thruster_saturation(scenario, ts)
    after = thruster_saturation(scenario, ts, [event])
    assert before["thrusters"][names[k]]["time_at_limit_s"] == pytest.approx(3.0)
    assert after["thrusters"][names[k]]["time_at_limit_s"] == pytest.approx(2.0)
    alive = np.arange(len(names)) != k
    commanded = remaining_allocation(scenario.vehicle, alive) @ tau
    rows = list(control_layout(scenario.vehicle).controlled)
    assert commanded[k] == 0.0
    assert allocation_matrix(scenario.vehicle.thrusters)[rows] @ commanded == pytest.approx(tau)
