"""Run figures: every plot writes a valid, non-blank PNG; missing optional columns are skipped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.image import imread

from uuv_casadi.plots import (
    plot_comparison,
    plot_run,
    plot_solve_time,
    plot_thrust,
    plot_tracking,
    plot_trajectory_3d,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def synthetic_run(seed: int = 0, full: bool = True) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 200.0, 0.5)
    ts: dict[str, np.ndarray] = {"t": t}
    ms = {"x": 5 + 0.0082 * t, "y": 5 + 0.0082 * t, "z": 12 - np.sin(0.008 * t + 300)}
    ms["psi"] = np.radians(0.23 * t)
    approach = np.exp(-t / 40.0)
    for axis, offset in zip(("x", "y", "z", "psi"), (-5.0, -5.0, -6.0, 0.3), strict=True):
        ts[f"ref_{axis}"] = ms[axis] + (-1.0 if axis == "z" else 0.0)
        ts[axis] = ts[f"ref_{axis}"] + offset * approach
        if full:
            ts[f"ms_{axis}"] = ms[axis]
            ts[f"est_{axis}"] = ts[axis] + rng.normal(0.0, 0.05, t.size)
    if full:
        ts["phase"] = np.where(t < 120.0, "long", "short")
        ts["solve_ms"] = np.where(t % 1.0 < 0.25, 5.0 + rng.random(t.size), np.nan)
        for k in range(1, 7):
            ts[f"T{k}"] = np.clip(800.0 * approach * np.cos(0.1 * k * t), -600.0, 600.0)
    return ts


def assert_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert len(data) > 10_000
    image = imread(path)
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert float(np.std(image[..., :3])) > 0.01  # something was drawn


def test_all_single_run_plots_write_valid_pngs(tmp_path):
    out = tmp_path / "run"  # created on demand
    limits = {f"T{i}": (-450.0, 600.0) for i in range(1, 7)}
    paths = plot_run(synthetic_run(), out, limits, attitude_limits_deg={"theta": 5.0})
    names = ["tracking.png", "trajectory_3d.png", "thrust.png", "solve_time.png"]
    assert [p.name for p in paths] == names
    for path in paths:
        assert path.parent == out
        assert_png(path)


def test_comparison_plot_overlays_runs(tmp_path):
    runs = {"PID": synthetic_run(1), "MPC": synthetic_run(2), "new MPC": synthetic_run(3)}
    (path,) = plot_comparison(runs, tmp_path)
    assert path.name == "comparison_tracking.png"
    assert_png(path)


def test_missing_optional_columns_are_skipped(tmp_path):
    ts = synthetic_run(full=False)  # no estimate, mother ship, phase, thrust or solve times
    assert [p.name for p in plot_tracking(ts, tmp_path)] == ["tracking.png"]
    assert [p.name for p in plot_trajectory_3d(ts, tmp_path)] == ["trajectory_3d.png"]
    assert plot_thrust(ts, tmp_path, {"T1": (-600.0, 600.0), "T2": (-600.0, 600.0)}) == []
    assert plot_solve_time(ts, tmp_path) == []
    ts["solve_ms"] = np.full_like(ts["t"], np.nan)  # a PID run: no solves at all
    assert plot_solve_time(ts, tmp_path) == []
    assert plot_comparison({"bad": {"t": ts["t"]}}, tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tracking.png", "trajectory_3d.png"]
    ts["T3"] = np.zeros_like(ts["t"])
    (thrust,) = plot_thrust(ts, tmp_path, {"T3": (-40.0, 51.5)})
    assert_png(thrust)


def test_tracking_shows_the_estimated_ship_and_the_rod_tip_against_the_tolerance():
    from uuv_casadi.plots import tracking_figure

    ts = synthetic_run()
    for axis in ("x", "y", "z", "psi"):  # an estimate that drifts off the true ship
        ts[f"est_ms_{axis}"] = ts[f"ms_{axis}"] + 0.01 * ts["t"]
    ts["rel_x_m"], ts["rel_y_m"] = 3.0 * np.exp(-ts["t"] / 50), 0.0 * ts["t"]
    ts["rel_height_m"] = 2.0 * np.exp(-ts["t"] / 80)
    t = ts["t"]
    ts["stage"] = np.select(
        [t < 20, t < 120, t < 150], ["acquire", "long_range", "approach"], "hover"
    )
    ts["phi"], ts["theta"] = 0.05 * np.sin(0.1 * t), 0.02 * np.cos(0.1 * t)
    fig = tracking_figure(ts, tolerance_m=0.4, attitude_limits_deg={"theta": 5.0, "phi": None})
    axes = fig.get_axes()
    assert len(axes) == 8
    labels = [line.get_label() for line in axes[0].get_lines()]
    assert "mother ship" in labels and "mother ship estimate" in labels
    tolerance = [ln for ln in axes[4].get_lines() if ln.get_label() == "docking tolerance 0.4 m"]
    assert tolerance and np.allclose(tolerance[0].get_ydata(), 0.4)
    attitude = {ln.get_label(): ln for ln in axes[6].get_lines()}
    np.testing.assert_allclose(attitude["roll"].get_ydata(), np.degrees(ts["phi"]))
    bounds = sorted(
        float(ln.get_ydata()[0]) for ln in axes[6].get_lines()[1:] if ln.get_ls() == ":"
    )
    assert bounds == [-5.0, 5.0]  # pitch's limit only: roll has none
    strip = axes[7]  # one row per visited stage, in the mission's order, spanning its time
    assert [label.get_text() for label in strip.get_yticklabels()] == [
        "acquire",
        "long_range",
        "approach",
        "hover",
    ]
    widths = [sum(w for _, w in _bar_spans(bars)) for bars in strip.collections]
    np.testing.assert_allclose(widths, [20.0, 100.0, 30.0, 49.5])  # to the next stage's start


def test_trajectory_axes_are_to_scale():
    from uuv_casadi.plots import trajectory_figure

    ts = synthetic_run()
    fig = trajectory_figure(ts)
    ax3, top = fig.get_axes()
    surface = {"x": [], "y": [], "z": [0.0]}  # the sea surface z = 0 is in view
    spans = [np.ptp(np.concatenate([ts[a], ts[f"ms_{a}"], surface[a]])) for a in ("x", "y", "z")]
    aspect = np.asarray(ax3.get_box_aspect())
    np.testing.assert_allclose(aspect / aspect.max(), np.array(spans) / max(spans), rtol=0.05)
    assert top.get_aspect() == 1.0  # equal: a metre east is a metre north


def _bar_spans(bars) -> list[tuple[float, float]]:
    """(start, width) of each bar of a `broken_barh` collection."""
    spans = []
    for path in bars.get_paths():
        xs = path.vertices[:, 0]
        spans.append((float(xs.min()), float(xs.max() - xs.min())))
    return spans


def test_thrust_limits_come_from_the_vehicle_and_may_be_left_out(tmp_path):
    """The limit lines are the vehicle file's per-thruster forward / reverse maxima (T200:
    51.5 N forward, 39.9 N reverse), no paper default; None draws the force alone."""
    from uuv_casadi.model.vehicle import load_vehicle
    from uuv_casadi.plots.run import thrust_figure, thrust_limits_of

    root = Path(__file__).resolve().parents[1]
    limits = thrust_limits_of(load_vehicle(root / "models" / "bluerov2_heavy.yaml").thrusters)
    assert limits["T1"] == (-39.9, 51.5) and len(limits) == 8
    ts = synthetic_run(full=False)
    ts["T1"] = ts["T2"] = np.zeros_like(ts["t"])
    fig = thrust_figure(ts, {"T1": limits["T1"], "T2": None})
    first, second = fig.get_axes()[:2]
    assert sorted(float(ln.get_ydata()[0]) for ln in first.get_lines()[1:]) == [-39.9, 51.5]
    assert len(second.get_lines()) == 1  # the force only
    (path,) = plot_thrust(ts, tmp_path, {"T1": limits["T1"], "T2": None})
    assert_png(path)


def test_no_docking_tolerance_line_without_a_tolerance():
    from uuv_casadi.plots import tracking_figure

    ts = synthetic_run()
    ts["rel_x_m"] = ts["rel_y_m"] = ts["rel_height_m"] = np.exp(-ts["t"] / 50)
    labels = [ln.get_label() for ln in tracking_figure(ts).get_axes()[4].get_lines()]
    assert not any(lb.startswith("docking tolerance") for lb in labels)
    assert "rod tip to fork" in labels
