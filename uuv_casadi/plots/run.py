"""PNG figures of docking runs, drawn on `matplotlib.figure.Figure` objects (no pyplot state).

Every function takes a timeseries mapping (column name -> 1-D array, time ``t`` in s,
positions in m, angles in rad), writes its PNG into `out_dir` (created if needed) and returns
the written paths. Optional columns that are missing are skipped; a figure with nothing to
show is not written. Headings are drawn unwrapped, in degrees; depth axes point down and
show the sea surface (z = 0). Every limit, threshold and phase switch has a legend entry;
where the run ended (docked, failed and why, or stopped) is marked when the caller says
how it ended (`style.Outcome`). Looks come from `plots.style`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator

from uuv_casadi.metrics.docking import tracking_errors
from uuv_casadi.mission.state_machine import Stage
from uuv_casadi.model.params import Thrusters
from uuv_casadi.plots import style
from uuv_casadi.plots.style import COLOR, Outcome, axis_label

Timeseries = Mapping[str, np.ndarray]
_AXES = (("x", "longitudinal x"), ("y", "lateral y"), ("z", "depth z"))
#: (column prefix, legend name, colour kind, line style, width, alpha): the mother ship a
#: wide translucent band under the rest, so a UUV on its track shows over it.
#: (column prefix, label, colour, style, width, alpha), drawn in this order: the UUV docks
#: above the ship, so after the rendezvous all five share x and y; each lies on a wider one
#: (the ship a pale band, the truth under the dotted estimate and the dashed reference).
_SERIES = (
    ("ms_", "mother ship", "ship", "-", 6.0, 0.4),
    ("", "UUV truth", "truth", "-", 2.6, 1.0),
    ("est_", "UUV estimate", "estimate", ":", 1.2, 1.0),
    ("ref_", "reference", "reference", "--", 1.0, 1.0),
    ("est_ms_", "mother ship estimate", "ship_estimate", "--", 1.0, 1.0),
)
DPI = style.RC["savefig.dpi"]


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
    for t_switch in _switch_times(ts):
        style.vline(ax, t_switch, "phase switch (long/short)")


def _shade_close_range(ax: Axes, ts: Timeseries) -> None:
    for start, end in _phase_spans(ts):
        ax.axvspan(
            start, end, color=COLOR["close_range"], alpha=0.08,
            label=style.once(ax, "close-range phase"),
        )  # fmt: skip


def outcome_of(
    ts: Timeseries, cause: str | None = None, success: bool | None = None
) -> Outcome | None:
    """How the run of `ts` ended, at its last sample: the metrics' `success` (docked) and
    `failure_cause` when given (the docking decision follows the last row, so the rows
    alone end in ``press_down``), else its last stage."""
    if "t" not in ts or len(ts["t"]) == 0:
        return None
    t = np.asarray(ts["t"], float)
    if success:
        return Outcome(float(t[-1]), "docked")
    if cause is not None:
        stage = "ended" if cause == "not_docked" else "failed"
        return Outcome(float(t[-1]), stage, cause.replace("_", " "))
    stages = np.asarray(ts["stage"]).astype(str) if "stage" in ts else None
    return style.outcome_of(t, stages, cause)


def tracking_figure(
    ts: Timeseries,
    tolerance_m: float | None = None,
    attitude_limits_deg: Mapping[str, float | None] | None = None,
    outcome: Outcome | None = None,
) -> Figure:
    """x, y, depth and heading of the UUV (truth, estimate), its reference and the mother
    ship (truth and the UUV's estimate of it), then the rod tip's horizontal distance from
    the fork (log axis: a distance is positive) against the docking tolerance
    (`tolerance_m`, the scenario's `mission.success_xy_m`; None: no line) and its height
    above the fork mouth (linear: it changes sign), roll and pitch against their limits
    (`attitude_limits_deg`: "phi", "theta"), close range shaded, where the run ended
    (`outcome`), and the mission's stages in a strip below: a reference that follows a
    wrong ship estimate shows as the two ship lines parting, not as a controller fault."""
    fig = Figure(figsize=(10, 16), layout="constrained")
    axes = fig.subplots(8, 1, sharex=True, height_ratios=[3, 3, 3, 3, 2.4, 2.4, 2.6, 1.2])
    t = np.asarray(ts["t"], dtype=float)
    panels = (*_AXES, ("psi", "heading psi"))
    for ax, (axis, quantity) in zip(axes[:4], panels, strict=True):
        heading = axis == "psi"
        for prefix, name, kind, ls, lw, alpha in _SERIES:
            values = _column(ts, prefix + axis, heading)
            if values is not None and np.any(np.isfinite(values)):
                ax.plot(t, values, ls=ls, lw=lw, alpha=alpha, color=COLOR[kind], label=name)
        truth = _column(ts, axis, heading)
        style.mark_end(ax, outcome, None if truth is None else float(truth[-1]))
        _mark_switches(ax, ts)
        _shade_close_range(ax, ts)
        ax.set_ylabel(axis_label(quantity, "deg" if heading else "m"))
    style.surface(axes[2])
    style.legend_of(axes[2], "sea surface")
    axes[2].invert_yaxis()
    style.legend(axes[0], ncols=2)
    _rod_tip_panels(axes[4], axes[5], ts, tolerance_m, outcome)
    _attitude_panel(axes[6], ts, attitude_limits_deg or {})
    _stage_strip(axes[7], ts)
    axes[-1].set_xlabel(axis_label("time", "s"))
    return fig


def _rod_tip_panels(
    distance: Axes, height: Axes, ts: Timeseries, tolerance_m: float | None, outcome
) -> None:
    """The rod tip's horizontal distance from the fork [m] (log) and height above it [m]."""
    t = np.asarray(ts["t"], dtype=float)
    rel = [_column(ts, c) for c in ("rel_x_m", "rel_y_m", "rel_height_m")]
    if all(c is not None for c in rel):
        horizontal = np.hypot(rel[0], rel[1])
        shown = np.where(horizontal > 0, horizontal, np.nan)  # log axis: 0 is off scale
        distance.plot(t, shown, lw=1.2, color=COLOR["horizontal"], label="rod tip to fork")
        if tolerance_m is not None:
            style.hline(distance, tolerance_m, f"docking tolerance {tolerance_m:g} m", "threshold")
        if np.any(np.isfinite(shown)):
            distance.set_yscale("log")
            distance.yaxis.set_major_locator(LogLocator(numticks=6))
        style.mark_end(distance, outcome, float(shown[-1]))
        height.plot(
            t, rel[2], lw=1.2, color=COLOR["vertical"], label="rod tip above the fork mouth"
        )
        style.hline(height, 0.0, "fork mouth (height 0)", "reference", ls="-")
        style.legend(distance)
        style.legend(height)
    for ax in (distance, height):
        _shade_close_range(ax, ts)
    distance.set_ylabel(axis_label("rod tip to fork, horizontal", "m"))
    height.set_ylabel(axis_label("rod tip height", "m"))


def _attitude_panel(ax: Axes, ts: Timeseries, limits_deg: Mapping[str, float | None]) -> None:
    """Roll and pitch [deg] (truth), each with its +-limit lines (dashed for roll, dotted
    for pitch, the limit colour) where it has one."""
    t = np.asarray(ts["t"], dtype=float)
    for axis, name, ls in (("phi", "roll", "--"), ("theta", "pitch", ":")):
        values = _column(ts, axis)
        if values is None:
            continue
        ax.plot(t, np.degrees(values), lw=1.0, color=COLOR[name], label=name)
        limit = limits_deg.get(axis)
        if limit is not None:
            for bound in (limit, -limit):
                style.hline(ax, bound, f"{name} limit ±{limit:g} deg", "limit", ls=ls)
    _shade_close_range(ax, ts)
    ax.set_ylabel(axis_label("attitude", "deg"))
    style.legend(ax, ncols=2)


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


@style.styled
def plot_tracking(
    ts: Timeseries,
    out_dir: str | Path,
    tolerance_m: float | None = None,
    attitude_limits_deg: Mapping[str, float | None] | None = None,
    outcome: Outcome | None = None,
) -> list[Path]:
    """``tracking.png`` (`tracking_figure`)."""
    figure = tracking_figure(ts, tolerance_m, attitude_limits_deg, outcome)
    return _save(figure, out_dir, "tracking.png")


def trajectory_figure(ts: Timeseries, outcome: Outcome | None = None) -> Figure:
    """Both vehicles' paths: in 3-D (NED, depth down, the sea surface z = 0 outlined) with
    equal scales on all axes, and from above (north up, east right) with an equal aspect;
    the ship's true track drawn over its dashed estimate, and from above as a wide pale
    band, so the UUV's path over it (it docks above the ship) leaves both in view; where
    each starts (circle, one legend entry) and where the UUV's run ended (`outcome`)."""
    fig = Figure(figsize=(13, 6.5), layout="constrained")
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    top = fig.add_subplot(1, 2, 2)
    lows, highs, end = [], [], None
    tracks = (
        ("est_ms_", "ship estimate", "ship_estimate", "--", 1.0, 2),
        ("ms_", "mother ship", "ship", "-", 2.0, 3),
        ("", "UUV", "truth", "-", 1.5, 4),
    )
    for prefix, name, kind, ls, lw, z in tracks:
        xyz = [_column(ts, prefix + a) for a in ("x", "y", "z")]
        if any(c is None or not np.any(np.isfinite(c)) for c in xyz):
            continue
        color = COLOR[kind]
        ax3.plot(*xyz, lw=lw, ls=ls, color=color, label=name, zorder=z)
        ax3.scatter(*(c[:1] for c in xyz), color=color, marker="o")
        band = {"lw": 5.0, "alpha": 0.45} if kind == "ship" else {"lw": lw}
        top.plot(xyz[1], xyz[0], ls=ls, color=color, label=name, zorder=z, **band)
        top.plot(xyz[1][:1], xyz[0][:1], "o", color=color)
        lows.append([np.nanmin(c) for c in xyz])
        highs.append([np.nanmax(c) for c in xyz])
        if prefix == "":
            end = [float(c[-1]) for c in xyz]
    if lows:  # metres alike on x, y and z: the box has the data's proportions
        low, high = np.min(lows, axis=0), np.max(highs, axis=0)
        low[2], high[2] = min(low[2], 0.0), max(high[2], 0.0)  # the surface in view
        span = high - low
        ax3.set_box_aspect(np.maximum(span, 1e-3 * max(span.max(), 1e-3)))
        xs, ys = (
            [low[0], high[0], high[0], low[0], low[0]],
            [low[1], low[1], high[1], high[1], low[1]],
        )
        ax3.plot(xs, ys, [0.0] * 5, color=COLOR["surface"], lw=1.2, label="sea surface (z = 0)")
    if lows:
        top.plot([], [], "o", color="gray", label="start (each track's colour)")
    if outcome is not None and end is not None:
        color, marker = COLOR[outcome.kind], style.MARKER[outcome.kind]
        ax3.scatter(*([v] for v in end), color=color, marker=marker, s=90, label=outcome.text)
        top.plot([end[1]], [end[0]], marker, color=color, ms=10, mec="black", label=outcome.text)
    ax3.set_xlabel(axis_label("x north", "m"))
    ax3.set_ylabel(axis_label("y east", "m"))
    ax3.set_zlabel(axis_label("depth z", "m"))
    ax3.invert_zaxis()
    style.legend(ax3)
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel(axis_label("y east", "m"))
    top.set_ylabel(axis_label("x north", "m"))
    top.set_title("top view")
    style.legend(top)
    return fig


@style.styled
def plot_trajectory_3d(
    ts: Timeseries, out_dir: str | Path, outcome: Outcome | None = None
) -> list[Path]:
    """``trajectory_3d.png`` (`trajectory_figure`)."""
    return _save(trajectory_figure(ts, outcome), out_dir, "trajectory_3d.png")


ThrustLimits = Mapping[str, tuple[float, float] | None]


def thrust_limits_of(thrusters: Thrusters) -> dict[str, tuple[float, float]]:
    """The `plot_thrust` limits of a vehicle's thrusters: name -> (reverse, forward) [N],
    from its parameters (`Thrusters.lower_N`, `upper_N`)."""
    pairs = zip(thrusters.units, thrusters.lower_N, thrusters.upper_N, strict=True)
    return {unit.name: (float(lo), float(hi)) for unit, lo, hi in pairs}


def thruster_roles(thrusters: Thrusters) -> dict[str, str]:
    """Each thruster's role from its place and direction in the vehicle file (body frame
    x forward, y starboard, z down): "surge", "sway", "heave" or "vectored" by the axis it
    pushes along, then where it sits ("bow", "stern", "port", "starboard")."""
    roles = {}
    for unit in thrusters.units:
        d = np.abs(np.asarray(unit.direction, dtype=float))
        axis = ("surge", "sway", "heave")[int(np.argmax(d))] if d.max() > 0.9 else "vectored"
        x, y = float(unit.position_m[0]), float(unit.position_m[1])
        where = [w for w, on in (("bow", x > 1e-3), ("stern", x < -1e-3),
                                 ("starboard", y > 1e-3), ("port", y < -1e-3)) if on]  # fmt: skip
        roles[unit.name] = " ".join([axis, *where])
    return roles


def thrust_figure(
    ts: Timeseries, limits_N: ThrustLimits, roles: Mapping[str, str] | None = None
) -> Figure | None:
    """Each thruster's force (N, the columns named in `limits_N`), labelled by name and
    role (`thruster_roles`), with its forward and reverse limit lines, the vehicle's
    (`thrust_limits_of`; None: drawn without them) and the phase switches, all in the
    legend. None when `ts` has none of the columns."""
    present = [n for n in limits_N if n in ts]
    if not present:
        return None
    roles = roles or {}
    rows = (len(present) + 1) // 2
    fig = Figure(figsize=(10, 2.2 * rows + 0.9), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, 2, sharex=True, sharey=True, squeeze=False)).ravel()
    t = np.asarray(ts["t"], dtype=float)
    for ax, name in zip(axes, present, strict=False):
        role = roles.get(name)
        title = name if role is None else f"{name} ({role})"
        ax.plot(t, np.asarray(ts[name], dtype=float), lw=0.8, color=COLOR["truth"],
                label="actual thrust")  # fmt: skip
        for limit, which in zip(limits_N[name] or (), ("reverse", "forward"), strict=False):
            style.hline(
                ax, limit, f"{which} limit", "limit", ls="--" if which == "forward" else ":"
            )
        _mark_switches(ax, ts)
        ax.set_title(title)
        ax.set_ylabel(axis_label(f"{name} thrust", "N"))
    for ax in axes[len(present) :]:
        ax.set_visible(False)
    for ax in axes[-2:]:
        ax.set_xlabel(axis_label("time", "s"))
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncols=len(labels))
    return fig


@style.styled
def plot_thrust(
    ts: Timeseries,
    out_dir: str | Path,
    limits_N: ThrustLimits,
    roles: Mapping[str, str] | None = None,
) -> list[Path]:
    """``thrust.png`` (`thrust_figure`); nothing without a thruster column."""
    fig = thrust_figure(ts, limits_N, roles)
    return [] if fig is None else _save(fig, out_dir, "thrust.png")


def solve_time_figure(
    ts: Timeseries,
    periods_s: Mapping[str, float] | None = None,
    board_clock_hz: float | None = None,
    ns_per_instruction: float = 1.0,
) -> Figure | None:
    """Solver time per step on a log axis with each phase's control period (the step's
    budget) and its median drawn over that phase's steps only, close range shaded; the
    legend below the axes (it would hide the outliers inside them). With `board_clock_hz`
    (a PIL run: ``solve_ms`` is the emulated board's time, `ns_per_instruction` each) the
    axis is the board's instructions per step, the budget the period's instructions at
    that clock (one per cycle), and a second axis the estimate at that clock [ms]. None
    without a solve."""
    solve = _column(ts, "solve_ms")
    if solve is None or not np.any(np.isfinite(solve) & (solve > 0)):
        return None
    t = np.asarray(ts["t"], dtype=float)
    board = board_clock_hz is not None
    per_ms = 1e6 / ns_per_instruction if board else 1.0  # y units per solve_ms
    y = np.where(solve > 0, solve * per_ms, np.nan)
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax = fig.subplots()
    name = "board instructions per step" if board else "solve time"
    ax.plot(t, y, ".", ms=2, color=COLOR["truth"], label=name)
    phases = np.asarray(ts["phase"]).astype(str) if "phase" in ts else np.full(t.size, "")
    for k, phase in enumerate(dict.fromkeys(phases)):
        mine = (phases == phase) & np.isfinite(y)
        if np.any(mine):
            median = float(np.median(y[mine]))
            value = f"{median / 1e6:.3g} M" if board else f"{median:.3g} ms"  # not 6.02e+05
            label = f"median, {phase} phase: {value}"
            spans = _phase_spans(ts, phase) if "phase" in ts else [(t[0], t[-1])]
            for start, end in spans:  # over the phase's own steps
                ax.plot([start, end], [median, median], color=COLOR["reference"], lw=1.1,
                        ls=("-", "--", "-.")[k % 3], label=style.once(ax, label))  # fmt: skip
    for k, (phase, period) in enumerate((periods_s or {}).items()):
        budget = period * (board_clock_hz if board else 1e3)
        what = f"at {board_clock_hz / 1e6:g} MHz, 1 instruction/cycle" if board else "budget"
        ls = ("--", ":", "-.")[k % 3]  # one style per phase
        style.hline(ax, budget, f"{phase} period {period:g} s ({what})", "budget", ls)
    _shade_close_range(ax, ts)
    ax.set_yscale("log")
    ax.set_xlabel(axis_label("time", "s"))
    if board:
        ax.set_ylabel(axis_label("board instructions per step (QEMU -icount)", "-"))
        to_ms = 1e3 / board_clock_hz
        right = ax.secondary_yaxis("right", functions=(lambda v: v * to_ms, lambda v: v / to_ms))
        right.set_ylabel(axis_label(f"estimate at {board_clock_hz / 1e6:g} MHz", "ms"))
    else:
        ax.set_ylabel(axis_label("solve time", "ms"))
    style.legend(ax, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3)
    return fig


@style.styled
def plot_solve_time(
    ts: Timeseries,
    out_dir: str | Path,
    periods_s: Mapping[str, float] | None = None,
    board_clock_hz: float | None = None,
    ns_per_instruction: float = 1.0,
) -> list[Path]:
    """``solve_time.png`` (`solve_time_figure`); nothing without a solve."""
    fig = solve_time_figure(ts, periods_s, board_clock_hz, ns_per_instruction)
    return [] if fig is None else _save(fig, out_dir, "solve_time.png")


#: Runs whose largest errors differ by more than this factor get a symlog axis (the
#: smallest run's scale as its linear part), so each run's error is visible.
SCALE_RATIO = 20.0


def comparison_figure(
    runs: Mapping[str, Timeseries], outcomes: Mapping[str, Outcome | None] | None = None
) -> Figure | None:
    """x, y, z [m] and psi [deg] errors of several runs overlaid, each run's end marked
    with its outcome; an axis whose runs' error scales differ by more than `SCALE_RATIO`
    is symlog with the smallest run's 95th percentile |error| as its linear range."""
    needed = ("t", "x", "y", "z", "psi", "ref_x", "ref_y", "ref_z", "ref_psi")
    usable = {label: ts for label, ts in runs.items() if all(c in ts for c in needed)}
    if not usable:
        return None
    outcomes = outcomes or {}
    fig = Figure(figsize=(10, 9.5), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    names = (("x error", "m"), ("y error", "m"), ("depth error", "m"), ("heading error", "deg"))
    scales: dict[str, list[float]] = {a: [] for a in ("x", "y", "z", "psi")}
    for label, ts in usable.items():
        errors = tracking_errors(ts)
        errors["psi"] = np.degrees(errors["psi"])
        outcome = outcomes.get(label)
        t = np.asarray(ts["t"], dtype=float)
        for ax, axis in zip(axes, ("x", "y", "z", "psi"), strict=True):
            (line,) = ax.plot(t, errors[axis], lw=1.0, label=label)
            finite = np.abs(errors[axis][np.isfinite(errors[axis])])
            if finite.size:
                scales[axis].append(float(np.percentile(finite, 95)))
            if outcome is not None:
                style.mark_end(ax, outcome, float(errors[axis][-1]), color=line.get_color(),
                               label=f"{label}: {outcome.text}")  # fmt: skip
    for ax, axis, (quantity, unit) in zip(axes, ("x", "y", "z", "psi"), names, strict=True):
        ax.axhline(0.0, color="black", lw=0.5)
        positive = [s for s in scales[axis] if s > 0]
        if len(positive) > 1 and max(positive) > SCALE_RATIO * min(positive):
            ax.set_yscale("symlog", linthresh=min(positive))
            quantity += " (symlog)"
        ax.set_ylabel(axis_label(quantity, unit))
    style.legend(axes[0], ncols=2)
    axes[-1].set_xlabel(axis_label("time", "s"))
    return fig


@style.styled
def plot_comparison(
    runs: Mapping[str, Timeseries],
    out_dir: str | Path,
    outcomes: Mapping[str, Outcome | None] | None = None,
) -> list[Path]:
    """``comparison_tracking.png`` (`comparison_figure`)."""
    fig = comparison_figure(runs, outcomes)
    return [] if fig is None else _save(fig, out_dir, "comparison_tracking.png")


def plot_run(
    ts: Timeseries,
    out_dir: str | Path,
    thrust_limits_N: ThrustLimits,
    tolerance_m: float | None = None,
    attitude_limits_deg: Mapping[str, float | None] | None = None,
    outcome: Outcome | None = None,
    thruster_roles: Mapping[str, str] | None = None,
    periods_s: Mapping[str, float] | None = None,
    board_clock_hz: float | None = None,
) -> list[Path]:
    """All single-run figures: tracking, 3-D trajectory, thrust and solve time. The limits
    drawn are the caller's: the vehicle's thrust limits (`thrust_limits_of`) and roles,
    the mission's docking tolerance, the phases' control periods [s]; None draws none.
    `board_clock_hz`: a PIL run (`solve_time_figure`)."""
    return [
        *plot_tracking(ts, out_dir, tolerance_m, attitude_limits_deg, outcome),
        *plot_trajectory_3d(ts, out_dir, outcome),
        *plot_thrust(ts, out_dir, thrust_limits_N, thruster_roles),
        *plot_solve_time(ts, out_dir, periods_s, board_clock_hz),
    ]
