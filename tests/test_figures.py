"""Each figure a reviewer opens, checked through its matplotlib objects (not pixels): the
legend names every limit, threshold, phase switch and the run's end with its cause; axis
labels carry units; depth axes point down and show the surface; scales suit the sign of
what they show (issue 36). Built from synthetic series: no run is flown."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from tests.test_campaign import _row
from tests.test_plots import synthetic_run
from uuv_casadi.campaign.dashboard import rounded, summary_html
from uuv_casadi.campaign.figures import plot_terminal_histograms, terminal_histogram_figure
from uuv_casadi.campaign.summary import summarise
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.plots.replay_figure import replay_figure
from uuv_casadi.plots.run import (
    comparison_figure,
    outcome_of,
    solve_time_figure,
    thrust_figure,
    thruster_roles,
    tracking_figure,
    trajectory_figure,
)
from uuv_casadi.plots.style import Outcome

UNIT = re.compile(r"\[[^\]]+\]$")  # "... [m]", "... [-]"


def run_series() -> dict[str, np.ndarray]:
    ts = synthetic_run()
    t = ts["t"]
    ts["stage"] = np.where(t < 150, "approach", "failed")
    ts["rel_x_m"], ts["rel_y_m"] = 3.0 * np.exp(-t / 50), 0.0 * t
    ts["rel_height_m"] = 2.0 * np.exp(-t / 80) - 0.5  # changes sign
    ts["phi"], ts["theta"] = 0.05 * np.sin(0.1 * t), 0.02 * np.cos(0.1 * t)
    for axis in ("x", "y", "z", "psi"):
        ts[f"est_ms_{axis}"] = ts[f"ms_{axis}"] + 0.01 * t
    return ts


def legend_labels(ax) -> list[str]:
    legend = ax.get_legend()
    return [] if legend is None else [text.get_text() for text in legend.get_texts()]


def assert_units(axes) -> None:
    for ax in axes:
        if ax.get_visible() and ax.get_ylabel() not in ("", "stage", "fixes"):
            assert UNIT.search(ax.get_ylabel()), ax.get_ylabel()
        if ax.get_xlabel():
            assert UNIT.search(ax.get_xlabel()), ax.get_xlabel()


def test_tracking_names_limits_switches_surface_and_the_end():
    ts = run_series()
    outcome = outcome_of(ts, "collision")
    assert outcome == Outcome(float(ts["t"][-1]), "failed", "collision")
    ts_docked = {**ts, "stage": np.where(ts["t"] < 150, "approach", "press_down")}
    docked = outcome_of(ts_docked, None, success=True)  # the docking decision follows the rows
    assert docked is not None and docked.text == "docked at 200 s"
    assert outcome_of(ts, "not_docked").text == "ended (not docked) at 200 s"
    fig = tracking_figure(ts, 0.4, {"theta": 5.0}, outcome)
    axes = fig.get_axes()
    assert_units(axes)
    top = legend_labels(axes[0])
    for name in (
        "UUV truth",
        "UUV estimate",
        "reference",
        "mother ship",
        "phase switch (long/short)",
    ):
        assert name in top
    assert "failed (collision) at 200 s" in top
    colours = {ln.get_label(): ln.get_color() for ln in axes[0].get_lines()}
    assert len({colours["UUV truth"], colours["UUV estimate"], colours["reference"]}) == 3
    depth = axes[2]
    assert depth.yaxis_inverted() and legend_labels(depth) == ["sea surface (z = 0)"]
    distance, height = axes[4], axes[5]
    assert distance.get_yscale() == "log"  # a distance: positive
    assert height.get_yscale() == "linear"  # a height above the fork: either sign
    assert "docking tolerance 0.4 m" in legend_labels(distance)
    attitude = axes[6]
    pitch = next(ln for ln in attitude.get_lines() if ln.get_label() == "pitch")
    limits = [ln for ln in attitude.get_lines() if ln.get_label().startswith("pitch limit")]
    assert "pitch limit ±5 deg" in legend_labels(attitude)
    assert limits and all(ln.get_color() != pitch.get_color() for ln in limits)


def test_trajectory_draws_the_surface_the_ship_over_its_estimate_and_the_end():
    ts = run_series()
    fig = trajectory_figure(ts, outcome_of(ts, "collision"))
    ax3, top = fig.get_axes()
    labels = legend_labels(ax3)
    assert "sea surface (z = 0)" in labels and "failed (collision) at 200 s" in labels
    order = {ln.get_label(): ln.get_zorder() for ln in top.get_lines()}
    assert order["mother ship"] > order["ship estimate"]
    assert_units([top])


def test_thrust_names_role_and_limits_in_the_legend():
    from pathlib import Path

    vehicle = load_vehicle(Path(__file__).resolve().parents[1] / "models" / "han2025_uuv.yaml")
    roles = thruster_roles(vehicle.thrusters)
    assert roles["T1"] == "surge stern" and roles["T4"] == "heave bow"
    ts = synthetic_run()
    fig = thrust_figure(ts, {f"T{k}": (-450.0, 600.0) for k in range(1, 7)}, roles)
    assert fig.axes[0].get_title() == "T1 (surge stern)"
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"forward limit", "reverse limit", "phase switch (long/short)"} <= set(labels)
    assert_units(fig.axes)


def test_solve_time_is_on_a_log_axis_with_the_budget_and_pil_is_named_as_instructions():
    ts = synthetic_run()
    ax = solve_time_figure(ts, {"long": 0.5, "short": 0.1}).axes[0]
    assert ax.get_yscale() == "log" and ax.get_ylabel() == "solve time [ms]"
    budgets = {
        ln.get_label(): ln.get_ydata()[0] for ln in ax.get_lines() if "period" in ln.get_label()
    }
    assert budgets == {"long period 0.5 s (budget)": 500.0, "short period 0.1 s (budget)": 100.0}
    board = solve_time_figure(ts, {"short": 0.1}, board_clock_hz=480e6).axes[0]
    assert board.get_ylabel() == "board instructions per step (QEMU -icount) [-]"
    (budget,) = [ln for ln in board.get_lines() if "period" in ln.get_label()]
    assert budget.get_ydata()[0] == pytest.approx(0.1 * 480e6)  # cycles in a period
    medians = [ln.get_label() for ln in board.get_lines() if ln.get_label().startswith("median")]
    assert medians and all(label.endswith(" M") and "e+" not in label for label in medians)
    data = board.get_lines()[0].get_ydata()
    np.testing.assert_allclose(data, np.where(ts["solve_ms"] > 0, ts["solve_ms"] * 1e6, np.nan))


def test_comparison_marks_each_end_and_gives_a_small_error_its_own_scale():
    good, bad = synthetic_run(1), synthetic_run(2)
    for axis in ("x", "y", "z", "psi"):  # 1000 times smaller errors
        good[axis] = good[f"ref_{axis}"] + 1e-3 * (good[axis] - good[f"ref_{axis}"])
    outcomes = {"qlpv_mpc": Outcome(199.5, "docked"), "pid": Outcome(199.5, "ended", "not docked")}
    fig = comparison_figure({"qlpv_mpc": good, "pid": bad}, outcomes)
    labels = legend_labels(fig.axes[0])
    assert "qlpv_mpc: docked at 200 s" in labels and "pid: ended (not docked) at 200 s" in labels
    assert all(ax.get_yscale() == "symlog" for ax in fig.axes)
    assert_units(fig.axes)


def test_replay_fixes_have_their_own_panel_and_colours_and_the_runs_estimate_is_overlaid():
    t = np.arange(0.0, 20.0, 0.5)
    rows = [
        {"t": v, "stage": "long_range", "est_ms_x": v, "est_ms_y": 1.0, "est_ms_z": 8.0} for v in t
    ]
    fixes = [
        {"t": v, "source": s, "used": u}
        for v in t[::4]
        for s in ("usbl", "optical")
        for u in (True, False)
    ]
    recorded = {"t": t[::2], "x": t[::2], "y": 1 + 0 * t[::2], "z": 8 + 0 * t[::2]}
    fig = replay_figure(rows, fixes, recorded)
    ship_x, fix_ax = fig.axes[0], fig.axes[3]
    assert "run's estimate (/mothership/estimate)" in legend_labels(ship_x)
    assert all(ln.get_ydata().min() >= 0 for ln in ship_x.get_lines()[1:])  # no fix marks here
    colours = {ln.get_label(): ln.get_color() for ln in fix_ax.get_lines()}
    assert len(set(colours.values())) == 4
    assert set(legend_labels(fix_ax)) == {
        "usbl used (10)",
        "usbl rejected (10)",
        "optical used (10)",
        "optical rejected (10)",
    }
    assert fig.axes[2].yaxis_inverted()
    assert legend_labels(fig.axes[2]) == ["sea surface (z = 0) 8 m above, off scale"]
    assert_units(fig.axes)


def test_terminal_histogram_ticks_counts_and_legend(tmp_path):
    rows = [_row(i, "qlpv_mpc", True, ex=0.0125 + 0.0005 * i) for i in range(12)]
    rows += [_row(i, "pid", True, ex=0.0150 + 0.0007 * i) for i in range(8)]
    assert plot_terminal_histograms(rows, ["qlpv_mpc", "pid"], tmp_path)
    fig = terminal_histogram_figure(rows, ["qlpv_mpc", "pid"])
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    for ax in fig.axes:
        assert ax.get_legend() is None  # the legend is the figure's, above the panels
        ticks = [t for t in ax.get_yticks() if ax.get_ylim()[0] <= t <= ax.get_ylim()[1]]
        assert all(float(t).is_integer() for t in ticks)
        boxes = [lb.get_window_extent(renderer) for lb in ax.get_xticklabels() if lb.get_text()]
        assert all(a.x1 < b.x0 for a, b in itertools.pairwise(boxes))  # apart
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "qlpv_mpc (12 docked)",
        "pid (8 docked)",
    ]


def test_summary_html_headings_captions_link_and_rounding(tmp_path):
    rows = [_row(i, "qlpv_mpc", True) for i in range(4)]
    summary = summarise(rows, ["qlpv_mpc"], {"seed": 1, "config": "c.yaml", "trials": 4})
    paths = plot_terminal_histograms(rows, ["qlpv_mpc"], tmp_path)
    page = summary_html(summary, paths)
    assert "<h2>Terminal errors of the docked trials</h2>" in page and "<figcaption>" in page
    assert "<a href='trials.csv'>trials.csv</a>" in page
    assert rounded("431.1500000000294 / 0.000123456789") == "431.2 / 0.0001235"
    assert rounded("19 / 20") == "19 / 20"


def test_tables_write_numbers_at_the_precision_they_carry():
    """comparison.md and the campaign's summary tables: a time on the run's grid to its
    0.01 s (431.1500000000294 s is 431.15, not 431), 1200 s as 1200 (not 1.2e+03), a small
    error written out (not 0.000123 as 1.23e-04), no float artefacts."""
    from uuv_casadi.campaign.summary import summary_markdown
    from uuv_casadi.reporting import comparison_table

    metrics = {
        "docking_time_s": 431.1500000000294, "phase_switch_time_s": 1200.0,
        "terminal_error": {"x_m": 0.000123456, "y_m": 12345.6}, "wall_time_s": 62.345,
        "convergence_time_s": {"x": 40.0},
    }  # fmt: skip
    lines = comparison_table({"qlpv_mpc": metrics}, False).splitlines()
    rows = {cells[0]: cells[1] for cells in (line.strip("| ").split(" | ") for line in lines)}
    assert rows["docking time [s]"] == "431.15" and rows["phase switch [s]"] == "1200"
    assert rows["terminal error x [m]"] == "0.000123"
    assert rows["terminal error y [m]"] == "12300" and rows["wall time [s]"] == "62.3"
    assert rows["convergence x [s]"] == "40" and rows["convergence y [s]"] == "-"
    trials = [{**_row(i, "qlpv_mpc", True), "docking_time_s": 1200.0 + 0.05 * i + 1e-13}
              for i in range(3)]  # fmt: skip
    trials[0]["terminal_error_x_m"] = 0.000123456
    table = summary_markdown(summarise(trials, ["qlpv_mpc"], paper_reference=False))
    assert "| docking time [s] median / p95 / max | 1200.05 / 1200.09 / 1200.1 |" in table
    assert "e+0" not in table and "e-0" not in table
    assert "| terminal error x [m] median / p95 / max | 0.02 / 0.02 / 0.02 |" in table


def test_a_phases_median_spans_its_steps_and_the_legend_hides_no_data():
    """solve_time.png: each phase's median over that phase's steps only (long: t < 120 s
    of the synthetic run), in a legend below the axes, not over the outliers."""
    ts = synthetic_run()
    fig = solve_time_figure(ts, {"long": 0.5, "short": 0.1})
    ax = fig.axes[0]
    medians = {ln.get_label(): ln for ln in ax.get_lines() if ln.get_label().startswith("median")}
    (long,) = [ln for name, ln in medians.items() if "long phase" in name]
    (short,) = [ln for name, ln in medians.items() if "short phase" in name]
    assert max(long.get_xdata()) <= 120.0 <= min(short.get_xdata())  # the switch: shared
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    legend = ax.get_legend().get_window_extent(canvas.get_renderer())
    assert legend.y1 < ax.get_window_extent(canvas.get_renderer()).y0  # below the axes


def test_the_top_view_keeps_the_ship_visible_under_the_uuv_and_names_the_starts():
    ts = run_series()
    _, top = trajectory_figure(ts, outcome_of(ts, "collision")).get_axes()
    lines = {ln.get_label(): ln for ln in top.get_lines()}
    assert lines["mother ship"].get_linewidth() > 2 * lines["UUV"].get_linewidth()
    assert lines["mother ship"].get_zorder() < lines["UUV"].get_zorder()
    assert "start (each track's colour)" in legend_labels(top)


def test_the_runs_estimate_lies_under_the_replays_as_a_band():
    t = np.arange(0.0, 20.0, 0.5)
    rows = [{"t": v, "stage": "hover", "est_ms_x": v, "est_ms_y": 1.0, "est_ms_z": 8.0} for v in t]
    recorded = {"t": t, "x": t, "y": 1 + 0 * t, "z": 8 + 0 * t}
    ship_x = replay_figure(rows, [], recorded).axes[0]
    replayed, run = ship_x.get_lines()[:2]
    assert run.get_label() == "run's estimate (/mothership/estimate)"
    assert run.get_zorder() < replayed.get_zorder()
    assert run.get_linewidth() > 2 * replayed.get_linewidth()


def test_a_streamed_timeseries_reads_back_with_its_text_columns_and_no_cut_line(tmp_path):
    """scripts/plot_run.py's reader: numbers as floats (an empty cell NaN), the phase and
    stage as text, a last line cut mid-write (a run still flying) left out."""
    from uuv_casadi.reporting import read_timeseries

    path = tmp_path / "timeseries.csv"
    path.write_text("t,x,phase,stage\n0,1.5,long,long_range\n0.25,,short,hover\n0.5,2")
    ts = read_timeseries(path)
    np.testing.assert_array_equal(ts["t"], [0.0, 0.25])
    assert np.isnan(ts["x"][1]) and ts["x"][0] == 1.5
    assert ts["phase"].tolist() == ["long", "short"] and ts["stage"][1] == "hover"


def test_tracking_lays_each_coinciding_line_on_a_wider_one():
    """After the rendezvous the UUV is above the ship: its truth, estimate and reference
    and the ship share x and y; each is drawn on a wider one, so none hides another."""
    ts = run_series()
    ax = tracking_figure(ts, 0.4, {"theta": 5.0}, outcome_of(ts, "collision")).axes[0]
    width = {ln.get_label(): ln.get_linewidth() for ln in ax.get_lines()}
    order = [ln.get_label() for ln in ax.get_lines()]
    assert width["mother ship"] > width["UUV truth"] > width["UUV estimate"] >= width["reference"]
    assert order.index("mother ship") < order.index("UUV truth") < order.index("UUV estimate")


def test_the_polar_speed_labels_lie_in_the_widest_empty_sector():
    """Bearings at 0, 90 and 120 deg leave 120-360 deg (240 deg) empty: the labels go to its
    middle, 240 deg; one bearing leaves the opposite one; bearings wrap around north."""
    from uuv_casadi.campaign.figures import _emptiest_bearing_deg

    assert _emptiest_bearing_deg(np.radians([0.0, 90.0, 120.0])) == pytest.approx(240.0)
    assert _emptiest_bearing_deg(np.radians([30.0])) == pytest.approx(210.0)
    assert _emptiest_bearing_deg(np.radians([350.0, 10.0, 100.0])) == pytest.approx(225.0)
