"""Figures of docking runs (PNG files; matplotlib `Figure` objects, no pyplot state)."""

from uuv_casadi.plots.run import (
    plot_comparison,
    plot_run,
    plot_solve_time,
    plot_thrust,
    plot_tracking,
    plot_trajectory_3d,
    tracking_figure,
    trajectory_figure,
)

__all__ = [
    "plot_comparison",
    "plot_run",
    "plot_solve_time",
    "plot_thrust",
    "plot_tracking",
    "plot_trajectory_3d",
    "tracking_figure",
    "trajectory_figure",
]
