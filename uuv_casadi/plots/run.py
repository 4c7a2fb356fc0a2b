"""PNG figures of docking runs, drawn on `matplotlib.figure.Figure` objects (no pyplot state).

Every function takes a timeseries mapping (column name -> 1-D array, time ``t`` in s,
positions in m, angles in rad), writes its PNG into `out_dir` (created if needed) and returns
the written paths. Optional columns that are missing are skipped; a figure with nothing to
show is not written. Headings are drawn unwrapped, in degrees; depth axes point down.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from uuv_casadi.metrics.docking import tracking_errors
from uuv_casadi.mission.state_machine import Stage
from uuv_casadi.model.params import Thrusters

Timeseries = Mapping[str, np.ndarray]
_AXES = (("x", "longitudinal x [m]"), ("y", "lateral y [m]"), ("z", "depth z [m]"))
_SERIES = (("", "UUV truth", "-"), ("est_", "UUV estimate", ":"), ("ref_", "reference", "--"))
DPI = 120


def _column(ts: Timeseries, name: str, heading: bool = False) -> np.ndarray | None:
    if name not in ts:
        return None
    values = np.asarray(ts[name], dtype=float)
    return np.degrees(np.unwrap(values)) if heading else values


def _save(fig: Figure, out_dir: str | Path, name: str) -> list[Path]:
    path = Path(out_dir)
    path.mkdir(parents=True, exist_ok=True)
    fig.savefig(path / name, dpi=DPI)
    return [path / name]


def _phase_spans(
    ts: Timeseries, phase: str = "short", column: str = "phase"
) -> list[tuple[float, float]]:
    """(start, end) times (s) of the runs of samples whose `column` equals `phase`."""
    if column not in ts:
        return []
    t, on = np.asarray(ts["t"], float), np.asarray(ts[column]).astype(str) == phase
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    return [(t[a], t[min(b, len(t) - 1)]) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _switch_times(ts: Timeseries) -> np.ndarray:
    if "phase" not in ts:
        return np.array([])
    phase = np.asarray(ts["phase"]).astype(str)
    return np.asarray(ts["t"], float)[1:][phase[1:] != phase[:-1]]


def _mark_switches(ax: Axes, ts: Timeseries) -> None:
    for k, t_switch in enumerate(_switch_times(ts)):
        ax.axvline(
            t_switch, color="grey", lw=0.8, ls="-.", label="phase switch" if k == 0 else None
        )


def _shade_close_range(ax: Axes, ts: Timeseries, label: bool = False) -> None:
    for k, (start, end) in enumerate(_phase_spans(ts)):
        name = "close range" if label and k == 0 else None
        ax.axvspan(start, end, color="tab:orange", alpha=0.08, label=name)


def tracking_figure(
    ts: Timeseries,
    tolerance_m: float | None = None,
    attitude_limits_deg: Mapping[str, float | None] | None = None,
) -> Figure:
    """x, y, depth and heading of the UUV (truth, estimate), its reference and the mother
    ship (truth and the UUV's estimate of it), then the rod tip's error from the fork
    (horizontal and vertical) against the docking tolerance (`tolerance_m`, the scenario's
    `mission.success_xy_m`; None: no line), roll and pitch against their limits
    (`attitude_limits_deg`: "phi", "theta"), close range shaded, and the mission's
    stages in a strip below: a reference that follows a wrong ship estimate shows as the
    two ship lines parting, not as a controller fault."""
    fig = Figure(figsize=(10, 14), layout="constrained")
    axes = fig.subplots(7, 1, sharex=True, height_ratios=[3, 3, 3, 3, 3, 3, 1.2])
    t = np.asarray(ts["t"], dtype=float)
    panels = (*_AXES, ("psi", "heading psi [deg]"))
    ships = (("ms_", "mother ship", "-"), ("est_ms_", "mother ship estimate", "--"))
    for ax, (axis, label) in zip(axes[:4], panels, strict=True):
        heading = axis == "psi"
        for prefix, name, style in (*_SERIES, *ships):
            values = _column(ts, prefix + axis, heading)
            if values is not None and np.any(np.isfinite(values)):
                ax.plot(t, values, ls=style, lw=1.0, label=name)
        _mark_switches(ax, ts)
        _shade_close_range(ax, ts, label=ax is axes[0])
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[2].invert_yaxis()
    axes[0].legend(loc="best", fontsize="small", ncols=2)
    _stage_strip(axes[6], ts)
    _attitude_panel(axes[5], ts, attitude_limits_deg or {})
    ax = axes[4]
    rel = [_column(ts, c) for c in ("rel_x_m", "rel_y_m", "rel_height_m")]
    if all(c is not None for c in rel):
        ax.plot(t, np.hypot(rel[0], rel[1]), lw=1.0, label="rod tip to fork, horizontal")
        ax.plot(t, rel[2], lw=1.0, label="rod tip above the fork mouth")
        if tolerance_m is not None:
            ax.axhline(tolerance_m, color="red", ls="--", lw=0.8, label="docking tolerance")
        ax.axhline(0.0, color="black", lw=0.5)
        ax.set_yscale("symlog", linthresh=0.1)
        ax.legend(loc="best", fontsize="small")
    _shade_close_range(ax, ts)
    ax.set_ylabel("rod tip error [m]")
    ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return fig


def _attitude_panel(ax: Axes, ts: Timeseries, limits_deg: Mapping[str, float | None]) -> None:
    """Roll and pitch [deg] (truth), each with its +-limit lines where it has one."""
    t = np.asarray(ts["t"], dtype=float)
    for axis, label, color in (("phi", "roll", "tab:purple"), ("theta", "pitch", "tab:green")):
        values = _column(ts, axis)
        if values is None:
            continue
        ax.plot(t, np.degrees(values), lw=1.0, color=color, label=label)
        limit = limits_deg.get(axis)
        if limit is not None:
            for bound in (limit, -limit):
                ax.axhline(bound, color=color, ls="--", lw=0.8)
    _shade_close_range(ax, ts)
    ax.set_ylabel("attitude [deg]")
    if ax.get_lines():
        ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)


def _stage_strip(ax: Axes, ts: Timeseries) -> None:
    """The mission's stage over time: one row of bars per stage the run visited."""
    spans_of = {s: _phase_spans(ts, s.value, "stage") for s in Stage}
    visited = [s for s in Stage if spans_of[s]]
    for row, stage in enumerate(visited):
        spans = spans_of[stage]
        ax.broken_barh(
            [(a, max(b - a, 1e-9)) for a, b in spans], (row - 0.4, 0.8), label=stage.value
        )
    ax.set_yticks(range(len(visited)), [s.value for s in visited], fontsize="small")
    ax.set_ylim(-0.6, max(len(visited), 1) - 0.4)
    ax.invert_yaxis()
    ax.set_ylabel("stage")
    ax.grid(alpha=0.3, axis="x")


def plot_tracking(
    ts: Timeseries,
    out_dir: str | Path,
    tolerance_m: float | None = None,
    attitude_limits_deg: Mapping[str, float | None] | None = None,
) -> list[Path]:
    """``tracking.png`` (`tracking_figure`)."""
    figure = tracking_figure(ts, tolerance_m, attitude_limits_deg)
    return _save(figure, out_dir, "tracking.png")


def trajectory_figure(ts: Timeseries) -> Figure:
    """Both vehicles' paths: in 3-D (NED, depth down) with equal scales on all axes, and
    from above (north up, east right) with an equal aspect."""
    fig = Figure(figsize=(13, 6.5), layout="constrained")
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    top = fig.add_subplot(1, 2, 2)
    lows, highs = [], []
    for prefix, name in (("", "UUV"), ("ms_", "mother ship"), ("est_ms_", "ship estimate")):
        xyz = [_column(ts, prefix + a) for a in ("x", "y", "z")]
        if any(c is None or not np.any(np.isfinite(c)) for c in xyz):
            continue
        style = "--" if prefix == "est_ms_" else "-"
        (line,) = ax3.plot(*xyz, lw=1.2, ls=style, label=name)
        ax3.scatter(*(c[:1] for c in xyz), color=line.get_color(), marker="o")
        top.plot(xyz[1], xyz[0], lw=1.2, ls=style, color=line.get_color(), label=name)
        top.plot(xyz[1][:1], xyz[0][:1], "o", color=line.get_color())
        lows.append([np.nanmin(c) for c in xyz])
        highs.append([np.nanmax(c) for c in xyz])
    if lows:  # metres alike on x, y and z: the box has the data's proportions
        span = np.max(highs, axis=0) - np.min(lows, axis=0)
        ax3.set_box_aspect(np.maximum(span, 1e-3 * max(span.max(), 1e-3)))
    ax3.set_xlabel("x north [m]")
    ax3.set_ylabel("y east [m]")
    ax3.set_zlabel("depth [m]")
    ax3.invert_zaxis()
    ax3.legend(loc="best")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("y east [m]")
    top.set_ylabel("x north [m]")
    top.set_title("top view")
    top.grid(alpha=0.3)
    return fig


def plot_trajectory_3d(ts: Timeseries, out_dir: str | Path) -> list[Path]:
    """``trajectory_3d.png`` (`trajectory_figure`)."""
    return _save(trajectory_figure(ts), out_dir, "trajectory_3d.png")


ThrustLimits = Mapping[str, tuple[float, float] | None]


def thrust_limits_of(thrusters: Thrusters) -> dict[str, tuple[float, float]]:
    """The `plot_thrust` limits of a vehicle's thrusters: name -> (reverse, forward) [N],
    from its parameters (`Thrusters.lower_N`, `upper_N`)."""
    pairs = zip(thrusters.units, thrusters.lower_N, thrusters.upper_N, strict=True)
    return {unit.name: (float(lo), float(hi)) for unit, lo, hi in pairs}


def thrust_figure(ts: Timeseries, limits_N: ThrustLimits) -> Figure | None:
    """Each thruster's force (N, the columns named in `limits_N`) with its (reverse,
    forward) limit lines, the vehicle's (`thrust_limits_of`); a thruster whose limits are
    None is drawn without them. None when `ts` has none of the columns."""
    present = [n for n in limits_N if n in ts]
    if not present:
        return None
    rows = (len(present) + 1) // 2
    fig = Figure(figsize=(10, 2.2 * rows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, 2, sharex=True, sharey=True, squeeze=False)).ravel()
    t = np.asarray(ts["t"], dtype=float)
    for ax, name in zip(axes, present, strict=False):
        ax.plot(t, np.asarray(ts[name], dtype=float), lw=0.8)
        for limit in limits_N[name] or ():
            ax.axhline(limit, color="red", ls="--", lw=0.8)
        _mark_switches(ax, ts)
        ax.set_ylabel(f"{name} [N]")
        ax.grid(alpha=0.3)
    for ax in axes[len(present) :]:
        ax.set_visible(False)
    for ax in axes[-2:]:
        ax.set_xlabel("time [s]")
    return fig


def plot_thrust(ts: Timeseries, out_dir: str | Path, limits_N: ThrustLimits) -> list[Path]:
    """``thrust.png`` (`thrust_figure`); nothing without a thruster column."""
    fig = thrust_figure(ts, limits_N)
    return [] if fig is None else _save(fig, out_dir, "thrust.png")


def plot_solve_time(ts: Timeseries, out_dir: str | Path) -> list[Path]:
    """``solve_time.png``: solver time per step (ms), the close-range phase shaded."""
    solve = _column(ts, "solve_ms")
    if solve is None or not np.any(np.isfinite(solve)):
        return []
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(np.asarray(ts["t"], dtype=float), solve, ".", ms=2, label="solve time")
    for k, (start, end) in enumerate(_phase_spans(ts)):
        ax.axvspan(
            start, end, color="tab:orange", alpha=0.15, label="close range" if k == 0 else None
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("solve time [ms]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    return _save(fig, out_dir, "solve_time.png")


def plot_comparison(runs: Mapping[str, Timeseries], out_dir: str | Path) -> list[Path]:
    """``comparison_tracking.png``: x, y, z (m) and psi (deg) errors of several runs overlaid."""
    needed = ("t", "x", "y", "z", "psi", "ref_x", "ref_y", "ref_z", "ref_psi")
    usable = {label: ts for label, ts in runs.items() if all(c in ts for c in needed)}
    if not usable:
        return []
    fig = Figure(figsize=(10, 9), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    units = ("x error [m]", "y error [m]", "depth error [m]", "heading error [deg]")
    for label, ts in usable.items():
        errors = tracking_errors(ts)
        errors["psi"] = np.degrees(errors["psi"])
        for ax, axis in zip(axes, ("x", "y", "z", "psi"), strict=True):
            ax.plot(np.asarray(ts["t"], dtype=float), errors[axis], lw=1.0, label=label)
    for ax, unit in zip(axes, units, strict=True):
        ax.axhline(0.0, color="black", lw=0.5)
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best")
    axes[-1].set_xlabel("time [s]")
    return _save(fig, out_dir, "comparison_tracking.png")


def plot_run(
    ts: Timeseries,
    out_dir: str | Path,
    thrust_limits_N: ThrustLimits,
    tolerance_m: float | None = None,
    attitude_limits_deg: Mapping[str, float | None] | None = None,
) -> list[Path]:
    """All single-run figures: tracking, 3-D trajectory, thrust and solve time. The limits
    drawn are the caller's: the vehicle's thrust limits (`thrust_limits_of`), the mission's
    docking tolerance; None draws none."""
    return [
        *plot_tracking(ts, out_dir, tolerance_m, attitude_limits_deg),
        *plot_trajectory_3d(ts, out_dir),
        *plot_thrust(ts, out_dir, thrust_limits_N),
        *plot_solve_time(ts, out_dir),
    ]
