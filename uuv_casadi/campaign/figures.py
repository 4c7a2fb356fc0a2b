"""Campaign figures (PNG; `matplotlib.figure.Figure` objects, no pyplot state).

- campaign_polar.png: per controller, success rate and median terminal error against the
  current's direction (compass: north up, clockwise; the towards-direction) and speed (the
  radius, kn); trials with the same current share one marker, sized by their count.
- terminal_error_hist.png: terminal errors x, y [m] and psi [deg] of the successful trials.
- failed_trajectories.png: the failed trials' rod tip relative to the fork (top view, and
  height above the fork against time).
- robustness.png (a robustness sweep): success rate with its Wilson 95 % interval, and the
  docked trials' median terminal |xy| error, against the model-error level e, one line per
  group.
A figure with nothing to show is not written.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from uuv_casadi.plots import style

DPI = style.RC["savefig.dpi"]
MAX_TRAJECTORIES = 30  # per controller in failed_trajectories.png


def _number(value: Any) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    return float(value) if ok else math.nan


def _groups(rows: Sequence[dict[str, Any]]) -> dict[tuple[float, float], list[dict[str, Any]]]:
    groups: dict[tuple[float, float], list[dict[str, Any]]] = {}
    for r in rows:
        direction, speed = (
            _number(r.get("current_direction_deg")),
            _number(r.get("current_speed_kn")),
        )
        if r.get("error") or not (math.isfinite(direction) and math.isfinite(speed)):
            continue
        groups.setdefault((round(direction, 3), round(speed, 4)), []).append(r)
    return groups


def _median_xy_error(rows: Sequence[dict[str, Any]]) -> float:
    """Median horizontal terminal error [m] of the successful rows (NaN without any)."""
    errors = [
        math.hypot(_number(r.get("terminal_error_x_m")), _number(r.get("terminal_error_y_m")))
        for r in rows
        if r.get("success") is True
    ]
    errors = [e for e in errors if math.isfinite(e)]
    return float(np.median(errors)) if errors else math.nan


def _compass(ax, theta: np.ndarray) -> None:
    """North up, clockwise; the speed labels along the widest empty sector between the
    markers at `theta` [rad] (so that no label runs through one), at most four of them."""
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    ax.set_rlabel_position(_emptiest_bearing_deg(theta))
    ax.yaxis.set_major_locator(MaxNLocator(nbins=4, prune="lower"))


def _emptiest_bearing_deg(theta: np.ndarray) -> float:
    """The middle of the widest gap between the bearings `theta` [rad], in degrees."""
    angles = np.sort(np.mod(np.degrees(np.asarray(theta, dtype=float)), 360.0))
    if angles.size == 0:
        return 135.0
    gaps = np.diff(np.append(angles, angles[0] + 360.0))
    widest = int(np.argmax(gaps))
    return float(np.mod(angles[widest] + gaps[widest] / 2.0, 360.0))


@style.styled
def plot_polar(
    rows: Sequence[dict[str, Any]], controllers: Sequence[str], out_dir: Path
) -> list[Path]:
    """campaign_polar.png: success rate and median terminal error vs current."""
    per = {c: _groups([r for r in rows if r.get("controller") == c]) for c in controllers}
    per = {c: g for c, g in per.items() if g}
    if not per:
        return []
    fig = Figure(figsize=(4.2 * len(per), 8.0), layout="constrained")
    for col, (name, groups) in enumerate(per.items()):
        keys = list(groups)
        theta = np.radians([k[0] for k in keys])
        radius = np.array([k[1] for k in keys])
        counts = np.array([len(groups[k]) for k in keys])
        rate = np.array([np.mean([r.get("success") is True for r in groups[k]]) for k in keys])
        error = np.array([_median_xy_error(groups[k]) for k in keys])
        size = 20.0 + 60.0 * counts / counts.max()
        ax = fig.add_subplot(2, len(per), col + 1, projection="polar")
        _compass(ax, theta)
        sc = ax.scatter(
            theta, radius, c=rate, s=size, cmap="RdYlGn", vmin=0.0, vmax=1.0, edgecolors="k"
        )
        ax.set_rlim(0.0, 1.15 * float(radius.max()) or 1.0)
        ax.set_title(f"{name}: success rate (radius: speed [kn])", fontsize=10)
        fig.colorbar(sc, ax=ax, shrink=0.7, label="success rate [-]")
        ax = fig.add_subplot(2, len(per), len(per) + col + 1, projection="polar")
        _compass(ax, theta)
        shown = np.isfinite(error)
        if np.any(shown):
            sc = ax.scatter(
                theta[shown],
                radius[shown],
                c=error[shown],
                s=size[shown],
                cmap="viridis",
                edgecolors="k",
            )
            fig.colorbar(sc, ax=ax, shrink=0.7, label="median terminal |xy| error [m]")
        ax.scatter(theta[~shown], radius[~shown], marker="x", color="red", label="no success")
        ax.set_rlim(0.0, 1.15 * float(radius.max()) or 1.0)
        ax.set_title(f"{name}: terminal error (radius: speed [kn])", fontsize=10)
    path = out_dir / "campaign_polar.png"
    fig.savefig(path, dpi=DPI)
    return [path]


@style.styled
def plot_terminal_histograms(
    rows: Sequence[dict[str, Any]], controllers: Sequence[str], out_dir: Path
) -> list[Path]:
    """terminal_error_hist.png (`terminal_histogram_figure`)."""
    fig = terminal_histogram_figure(rows, controllers)
    if fig is None:
        return []
    path = out_dir / "terminal_error_hist.png"
    fig.savefig(path, dpi=DPI)
    return [path]


def terminal_histogram_figure(
    rows: Sequence[dict[str, Any]], controllers: Sequence[str]
) -> Figure | None:
    """Histograms of the successful trials' terminal errors (about sqrt(n) bins, at most
    five x ticks, whole trial counts, one legend above the panels); None without any."""
    panels = (
        ("terminal_error_x_m", "terminal error x [m]"),
        ("terminal_error_y_m", "terminal error y [m]"),
        ("terminal_error_psi_deg", "terminal error psi [deg]"),
    )
    docked = {
        c: [r for r in rows if r.get("controller") == c and r.get("success") is True]
        for c in controllers
    }
    if not any(docked.values()):
        return None
    fig = Figure(figsize=(12.0, 3.6), layout="constrained")
    for k, (key, label) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1)
        values = {c: np.array([_number(r.get(key)) for r in rs]) for c, rs in docked.items()}
        values = {c: v[np.isfinite(v)] for c, v in values.items()}
        finite = [v for v in values.values() if v.size]
        if not finite:
            continue
        pooled = np.concatenate(finite)
        count = int(np.clip(np.sqrt(pooled.size), 5, 30))  # about sqrt(n) bins
        bins = np.histogram_bin_edges(pooled, bins=count)
        for name, v in values.items():
            if v.size:
                ax.hist(v, bins=bins, alpha=0.55, label=f"{name} ({v.size} docked)")
        ax.set_xlabel(label)
        ax.set_ylabel("trials [-]")
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5))  # tick labels that do not touch
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # a count is whole
    handles, labels = fig.axes[0].get_legend_handles_labels() if fig.axes else ([], [])
    if labels:  # one legend above the panels, over no bar
        fig.legend(handles, labels, loc="outside upper center", ncols=len(labels))
    return fig


@style.styled
def plot_failed_trajectories(
    trajectories: Mapping[str, Sequence[tuple[int, dict[str, list[float]]]]], out_dir: Path
) -> list[Path]:
    """failed_trajectories.png: per controller, (trial, trajectory) of failed trials."""
    shown = {c: list(t)[:MAX_TRAJECTORIES] for c, t in trajectories.items() if t}
    if not shown:
        return []
    fig = Figure(figsize=(10.0, 4.0 * len(shown)), layout="constrained")
    for row, (name, items) in enumerate(shown.items()):
        top = fig.add_subplot(len(shown), 2, 2 * row + 1)
        side = fig.add_subplot(len(shown), 2, 2 * row + 2)
        for trial, traj in items:
            top.plot(traj["rel_y_m"], traj["rel_x_m"], lw=0.8, label=f"trial {trial}")
            side.plot(traj["t"], traj["rel_height_m"], lw=0.8)
        top.plot([0.0], [0.0], "k+", ms=12)
        top.set_xlabel("lateral error y [m]")
        top.set_ylabel("longitudinal error x [m]")
        top.set_title(f"{name}: failed trials, rod tip relative to the fork", fontsize=10)
        side.axhline(0.0, color="k", lw=0.6)
        side.set_xlabel("t [s]")
        side.set_ylabel("height above the fork [m]")
        if len(items) <= 10:
            top.legend(fontsize=7)
    path = out_dir / "failed_trajectories.png"
    fig.savefig(path, dpi=DPI)
    return [path]


@style.styled
def plot_robustness(rows: Sequence[dict[str, Any]], path: Path) -> list[Path]:
    """robustness.png: per group, success rate [%] with Wilson 95 % bars and the median
    terminal |xy| error [m] of the docked trials against the level e (e = 0: nominal)."""
    flown = [r for r in rows if r.get("trials")]
    if not flown:
        return []
    groups = list(dict.fromkeys(str(r["group"]) for r in flown))
    fig = Figure(figsize=(9.0, 3.6), layout="constrained")
    rate_ax, error_ax = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    offsets = 0.004 * (np.arange(len(groups)) - (len(groups) - 1) / 2)  # bars side by side
    for group, offset in zip(groups, offsets, strict=True):
        mine = sorted((r for r in flown if r["group"] == group), key=lambda r: r["level"])
        e = np.array([r["level"] for r in mine]) + offset
        rate = 100 * np.array([r["rate"] for r in mine])
        bounds = [[r["rate"] - r["wilson_lo"], r["wilson_hi"] - r["rate"]] for r in mine]
        bars = 100 * np.maximum(np.array(bounds).T, 0.0)  # k = n: hi is 1 - 1 ulp
        label = group.replace("_", " ")
        rate_ax.errorbar(e, rate, yerr=bars, marker="o", capsize=3, label=label)
        error = np.array([_number(r.get("terminal_xy_m_median")) for r in mine])
        error_ax.plot(e, error, marker="o", label=label)
    rate_ax.set_xlabel("model error level e (coefficients in [1 - e, 1 + e] x nominal)")
    rate_ax.set_ylabel("docked [%] (Wilson 95 %)")
    rate_ax.set_ylim(-2.0, 102.0)
    rate_ax.grid(alpha=0.3)
    rate_ax.legend(fontsize=8)
    if not any(r.get("docked") for r in flown):
        error_ax.text(0.5, 0.5, "no trial docked", ha="center", transform=error_ax.transAxes)
    error_ax.set_xlabel("model error level e")
    error_ax.set_ylabel("median terminal |xy| error, docked [m]")
    error_ax.grid(alpha=0.3)
    fig.savefig(path, dpi=DPI)
    return [path]
