"""Docking metrics against hand-computed answers on synthetic error signals."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uuv_casadi.metrics import MetricBands, compute_metrics, write_metrics
from uuv_casadi.metrics.docking import convergence_time, overshoot, terminal_rms

T = np.round(np.arange(0.0, 100.0 + 1e-9, 0.01), 10)


def series(t: np.ndarray = T, **errors: np.ndarray) -> dict[str, np.ndarray]:
    """A timeseries whose truth is a moving reference plus the given errors (default 0)."""
    refs = {"x": 10 + 0.3 * t, "y": -4 + 0.1 * t, "z": 12 + np.sin(0.01 * t), "psi": 0.05 * t}
    ts: dict[str, np.ndarray] = {"t": t}
    for axis, ref in refs.items():
        ts[f"ref_{axis}"] = ref
        ts[axis] = ref + errors.get(axis, np.zeros_like(t))
    ts["solve_ms"] = np.full_like(t, np.nan)
    ts["constraint_violation"] = np.zeros_like(t)
    return ts


def metrics(ts, docking_time_s=None, **kwargs):
    args = {"success": True, "failure_cause": None, "phase_switch_time_s": 40.0}
    args.update(kwargs)
    return compute_metrics(ts, docking_time_s=docking_time_s, wall_time_s=2.5, **args)


def test_exponential_decay_converges_at_10_ln_6():
    result = metrics(series(x=3.0 * np.exp(-T / 10.0)))
    assert result["convergence_time_s"]["x"] == pytest.approx(10.0 * math.log(6.0), abs=1e-4)
    assert result["overshoot"]["x_m"] == pytest.approx(0.5, abs=1e-3)  # monotone: the band edge
    assert result["convergence_time_s"]["y"] == 0.0  # never left the band


def test_overshooting_lateral_error():
    # 2 m -> -1 m at t = 30 s -> 0 at t = 60 s: enters the band at 15 s, dips to -1 m,
    # and is last outside it at -0.5 m on the way back, t = 45 s.
    y_error = np.interp(T, [0.0, 30.0, 60.0, 100.0], [2.0, -1.0, 0.0, 0.0])
    result = metrics(series(y=y_error))
    assert result["overshoot"]["y_m"] == pytest.approx(1.0, abs=1e-12)
    assert result["convergence_time_s"]["y"] == pytest.approx(45.0, abs=1e-9)


def test_heading_overshoot_is_the_largest_error_and_is_wrapped():
    psi_error = np.radians(np.interp(T, [0.0, 20.0, 40.0, 100.0], [0.0, 10.0, 0.0, 0.0]))
    ts = series(psi=psi_error)
    ts["ref_psi"] = ts["ref_psi"] + 2 * math.pi * np.round(T / 30.0)  # +k 2 pi jumps
    result = metrics(ts)
    assert result["overshoot"]["psi_deg"] == pytest.approx(10.0, abs=1e-9)
    assert result["convergence_time_s"]["psi"] == pytest.approx(36.0, abs=1e-9)  # |e| = 2 deg


def test_terminal_error_is_the_rms_of_the_last_window():
    x_error = 0.4 * np.sin(2 * math.pi * T / 5.0)
    psi_error = np.radians(3.0) * np.cos(2 * math.pi * T / 2.5)  # 3 deg at the end
    result = metrics(series(x=x_error, psi=psi_error), success=False, failure_cause="timeout")
    assert result["terminal_error"]["x_m"] == pytest.approx(0.4 / math.sqrt(2), rel=1e-6)
    assert result["terminal_error"]["psi_deg"] == pytest.approx(3.0 / math.sqrt(2), rel=1e-6)
    assert result["terminal_error"]["y_m"] == 0.0
    assert result["convergence_time_s"]["x"] == 0.0  # 0.4 m never leaves the 0.5 m band
    assert result["convergence_time_s"]["psi"] is None  # outside the 2 deg band at the last sample


def test_terminal_window_ends_at_docking_contact():
    y_error = np.where(T <= 60.0, 0.3 * np.sin(2 * math.pi * T / 10.0), 5.0)
    result = metrics(series(y=y_error), docking_time_s=60.0)
    assert result["terminal_error"]["y_m"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-6)
    short = metrics(series(y=y_error), docking_time_s=60.0, bands=MetricBands(terminal_window_s=5))
    assert short["terminal_error"]["y_m"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-6)


def test_unit_helpers_on_edge_cases():
    t = np.array([0.0, 1.0, 2.0])
    assert convergence_time(t, np.array([0.0, 0.0, 1.0]), 0.5) is None
    assert convergence_time(t, np.array([1.0, 0.0, 0.0]), 0.5) == pytest.approx(0.5)
    assert overshoot(np.array([3.0, 2.0, 1.0]), 0.5) is None
    assert terminal_rms(t, np.array([1.0, -1.0, 1.0]), 2.0, 30.0) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no samples in the terminal window"):
        terminal_rms(t, np.zeros(3), -50.0, 30.0)


def test_solve_times_violations_and_json(tmp_path):
    ts = series(x=np.full_like(T, 2.0))  # never converges in x
    ts["solve_ms"][:100] = np.arange(1.0, 101.0)
    ts["constraint_violation"][500] = 0.25
    result = metrics(ts, docking_time_s=None, success=False, failure_cause="timeout")
    assert result["solve_time_ms"] == pytest.approx({"median": 50.5, "p99": 99.01, "max": 100.0})
    assert result["max_constraint_violation"] == 0.25
    assert result["convergence_time_s"]["x"] is None
    assert result["overshoot"]["x_m"] is None
    path = write_metrics(tmp_path / "metrics.json", result)
    loaded = json.loads(path.read_text())
    assert loaded == result
    for key in ("success", "failure_cause", "docking_time_s", "phase_switch_time_s", "overshoot",
                "convergence_time_s", "terminal_error", "max_constraint_violation",
                "solve_time_ms", "wall_time_s"):  # fmt: skip
        assert key in loaded
    assert set(loaded["overshoot"]) >= {"y_m", "psi_deg"}
    assert set(loaded["terminal_error"]) >= {"x_m", "y_m", "psi_deg"}
    assert loaded["docking_time_s"] is None and loaded["phase_switch_time_s"] == 40.0
    assert loaded["failure_cause"] == "timeout" and loaded["wall_time_s"] == 2.5
    no_solves = metrics(series())
    assert no_solves["solve_time_ms"] == {"median": None, "p99": None, "max": None}


def test_bad_timeseries_is_rejected():
    ts = series()
    del ts["ref_z"]
    with pytest.raises(ValueError, match="lacks column"):
        metrics(ts)
    ts = series()
    ts["x"] = ts["x"][:-1]
    with pytest.raises(ValueError, match="equal length"):
        metrics(ts)
    with pytest.raises(ValueError, match="expected a positive band"):
        MetricBands(position_m=0.0)


def test_overshoot_past_target_is_the_far_side_excursion() -> None:
    from uuv_casadi.metrics.docking import overshoot_past_target

    t = np.linspace(0.0, 10.0, 1001)
    approach = -3.0 * np.exp(-t)  # settles from below without crossing
    assert overshoot_past_target(approach) == 0.0
    ringing = -3.0 * np.exp(-0.3 * t) * np.cos(2.0 * t)  # crosses, first peak above zero
    peaks = ringing[ringing > 0]
    assert overshoot_past_target(ringing) == pytest.approx(peaks.max())
    assert overshoot_past_target(np.array([0.0, 0.2, -0.5])) == pytest.approx(0.5)


def test_a_heading_that_starts_180_deg_off_has_no_overshoot_past_target():
    """The heading error runs 179 deg -> 181 deg (shown wrapped as -179) -> 360 (= 0): a
    turn through the wrap onto the target, never past it. Before the fix the wrap counted
    as a crossing and scored a 179 deg overshoot."""
    import math

    import numpy as np

    from uuv_casadi.frames import wrap_angle
    from uuv_casadi.metrics.docking import continuous_heading, overshoot_past_target

    true_error = np.radians(np.linspace(179.0, 360.0, 400))
    wrapped = np.asarray(wrap_angle(true_error))
    assert np.any(np.diff(np.sign(wrapped)) != 0)  # the wrapped series does change sign
    assert overshoot_past_target(continuous_heading(wrapped)) == 0.0
    np.testing.assert_allclose(continuous_heading(wrapped), true_error - 2 * math.pi, atol=1e-12)
    past = np.radians(np.concatenate([np.linspace(170.0, 365.0, 300), np.linspace(365, 360, 50)]))
    assert math.degrees(
        overshoot_past_target(continuous_heading(np.asarray(wrap_angle(past))))
    ) == (pytest.approx(5.0, abs=1e-9))  # a real 5 deg overshoot past the target is still seen


def test_a_run_is_scored_against_the_truth_and_what_it_tracked():
    """The controller tracks its estimate perfectly, but the estimate is 2 m off in y: the
    truth's terminal error is 2 m, the tracked one 0 (the guidance failed, not the
    controller); without trk_* columns the tracked score is absent (None)."""
    ts = series(y=np.full_like(T, 2.0))
    assert metrics(ts)["terminal_error_tracked"] is None
    for axis in ("x", "y", "z", "psi"):
        ts[f"trk_{axis}"] = ts[axis]
    result = metrics(ts)
    assert result["terminal_error"]["y_m"] == pytest.approx(2.0)
    assert result["terminal_error_tracked"] == {"x_m": 0.0, "y_m": 0.0, "z_m": 0.0, "psi_deg": 0.0}


def test_a_tighter_band_settles_later_by_hand():
    """x error 3 e^(-t/10) m leaves |e| <= b for good at t = 10 ln(3 / b): 10 ln 6 in the
    0.5 m band, 10 ln 60 (23 s later) in a 0.05 m one; a heading error falling linearly
    from 10 deg at 20 s to 0 at 40 s is within 2 deg from 36 s, within 1 deg from 38 s."""
    psi_error = np.radians(np.interp(T, [0.0, 20.0, 40.0, 100.0], [0.0, 10.0, 0.0, 0.0]))
    ts = series(x=3.0 * np.exp(-T / 10.0), psi=psi_error)
    paper = metrics(ts)
    tight = metrics(ts, bands=MetricBands(position_m=0.05, heading_deg=1.0))
    assert paper["convergence_time_s"]["x"] == pytest.approx(10.0 * math.log(6.0), abs=1e-4)
    assert tight["convergence_time_s"]["x"] == pytest.approx(10.0 * math.log(60.0), abs=1e-4)
    assert tight["overshoot"]["x_m"] == pytest.approx(0.05, abs=1e-4)  # monotone: the edge
    assert paper["convergence_time_s"]["psi"] == pytest.approx(36.0, abs=1e-9)
    assert tight["convergence_time_s"]["psi"] == pytest.approx(38.0, abs=1e-9)


def test_a_run_is_scored_with_its_scenarios_bands(tmp_path):
    """`mission_metrics` (run, compare, campaigns, suite) uses the scenario's `metrics:`."""
    from uuv_casadi.reporting import mission_metrics
    from uuv_casadi.scenario import load_scenario
    from uuv_casadi.simulation.log import MissionResult

    from .conftest import scenario_variant

    ts = series(x=3.0 * np.exp(-T / 10.0))
    for column in ("depth_violation_m", "theta", "phi", "slack"):
        ts[column] = np.zeros_like(T)

    class Flown(MissionResult):
        def timeseries(self) -> dict[str, np.ndarray]:
            return ts

    result = Flown(controller="qlpv_mpc", seed=0, success=True, docking_time_s=90.0)
    bands = {"position_m": 0.05, "heading_deg": 2.0, "terminal_window_s": 30.0}
    scenario = load_scenario(scenario_variant(tmp_path, lambda d: d.update(metrics=bands)))
    assert scenario.settings.metrics == MetricBands(0.05, 2.0, 30.0)
    scored = mission_metrics(scenario, result)
    assert scored["convergence_time_s"]["x"] == pytest.approx(10.0 * math.log(60.0), abs=1e-4)
