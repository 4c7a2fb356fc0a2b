"""The replay's figure: the tracked mother ship, the fixes used and rejected, the stage."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from uuv_casadi.plots import style
from uuv_casadi.plots.style import COLOR, axis_label

#: The fix panel's rows, top to bottom: (source, used), each its own colour (`style.COLOR`).
FIX_ROWS = (("usbl", True), ("usbl", False), ("optical", True), ("optical", False))


def fix_row_name(source: str, used: bool) -> str:
    return f"{source} {'used' if used else 'rejected'}"


def replay_figure(
    rows: Sequence[dict[str, Any]],
    fixes: Sequence[dict[str, Any]],
    recorded: Mapping[str, np.ndarray] | None = None,
) -> Figure:
    """The replay's estimate of the ship's x, y and depth [m] (depth down, the sea surface
    drawn), the run's own estimate from the log where `recorded` has it (``t`` [s], ``x``,
    ``y``, ``z`` [m]) as a wide pale band under it (where they agree, both stay in view),
    each fix's delivery in its own panel (one row and colour per sensor and status, the
    count in the legend), and the mission stage."""
    fig = Figure(figsize=(9, 10), layout="constrained")
    axes = fig.subplots(5, 1, sharex=True, height_ratios=[3, 3, 3, 1.6, 1.6])
    t = np.array([r["t"] for r in rows], dtype=float)
    names = (("x", "ship x north"), ("y", "ship y east"), ("z", "ship depth z"))
    for ax, (axis, quantity) in zip(axes[:3], names, strict=True):
        ax.plot(t, [r[f"est_ms_{axis}"] for r in rows], color=COLOR["ship_estimate"], lw=1.4,
                label="replay's estimate")  # fmt: skip
        if recorded is not None and axis in recorded and len(recorded[axis]):
            ax.plot(recorded["t"], recorded[axis], lw=4.0, alpha=0.4, color=COLOR["estimate"],
                    zorder=1.5, label="run's estimate (/mothership/estimate)")  # fmt: skip
        ax.set_ylabel(axis_label(quantity, "m"))
    style.surface(axes[2])
    axes[2].invert_yaxis()
    style.legend(axes[0])
    style.legend_of(axes[2], "sea surface")
    fix_ax = axes[3]
    for row, (source, used) in enumerate(FIX_ROWS):
        name = fix_row_name(source, used)
        times = [f["t"] for f in fixes if f["source"] == source and f["used"] is used]
        fix_ax.plot(times, np.full(len(times), row), "|" if used else "x", ms=7,
                    color=COLOR[name], label=f"{name} ({len(times)})", ls="none")  # fmt: skip
    fix_ax.set_yticks(range(len(FIX_ROWS)), [fix_row_name(*r) for r in FIX_ROWS])
    fix_ax.set_ylim(len(FIX_ROWS) - 0.5, -0.5)
    fix_ax.set_ylabel("fixes")
    fix_ax.legend(ncols=4, loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    stages = [r["stage"] for r in rows]
    visited = list(dict.fromkeys(stages))
    axes[4].step(t, [visited.index(s) for s in stages], where="post", color=COLOR["reference"])
    axes[4].set_yticks(range(len(visited)), visited)
    axes[4].set_ylabel("stage")
    axes[4].set_xlabel(axis_label("time", "s"))
    return fig


@style.styled
def plot_replay(
    rows: Sequence[dict[str, Any]],
    fixes: Sequence[dict[str, Any]],
    out_dir: Path,
    recorded: Mapping[str, np.ndarray] | None = None,
) -> Path:
    """replay.png (`replay_figure`)."""
    path = Path(out_dir) / "replay.png"
    replay_figure(rows, fixes, recorded).savefig(path, dpi=style.RC["savefig.dpi"])
    return path
