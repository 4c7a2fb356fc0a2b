"""The mission's timeseries: one row per control step (`COLUMNS`), and the run's outcome.

Truth and estimate side by side: the UUV's true state and its navigation estimate, the
true and the estimated mother ship, the reference the controller would have had with
perfect guidance (the true docking point plus the mission's offset), the command and the
actual thrust, the solve's figures, and the true rod tip relative to the fork.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from uuv_casadi.controller.interface import Command
from uuv_casadi.mission.state_machine import Stage
from uuv_casadi.model.layout import (
    ETA,
    ETA_NAMES,
    INPUT_NAMES,
    NAVIGATION,
    NU_NAMES,
    POSE,
    POSE_NAMES,
    StateLayout,
)

_HEAD = (
    "t", "phase", "stage",
    "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
    "est_x", "est_y", "est_z", "est_theta", "est_psi",
    "ms_x", "ms_y", "ms_z", "ms_psi", "est_ms_x", "est_ms_y", "est_ms_z", "est_ms_psi",
    "ref_x", "ref_y", "ref_z", "ref_psi",
    "tau_u", "tau_v", "tau_w", "tau_q", "tau_r",
)  # fmt: skip
_TAIL = (
    "slack", "solve_ms", "solver_ok", "constraint_violation", "depth_violation_m",
    "rel_x_m", "rel_y_m", "rel_height_m", "optical_confidence",
)  # fmt: skip


@functools.lru_cache(maxsize=8)
def columns(n_thrusters: int) -> tuple[str, ...]:
    """The timeseries columns for a vehicle with n thrusters (actual thrust T1..Tn [N])."""
    return _HEAD + tuple(f"T{i + 1}" for i in range(n_thrusters)) + _TAIL


#: The columns of the shipped six-thruster vehicle.
COLUMNS = columns(6)

_MOTHERSHIP = ("x", "y", "z", "psi")


@dataclass(frozen=True)
class StepRecord:
    """Everything one row shows (SI units, rad; poses are eta = [x, y, z, phi, theta, psi]).

    plant: the plant state (its layout first: [nu; eta]); navigation: the `NAVIGATION`
    estimate; mothership_estimate: the first predicted pose, None without guidance;
    reference_true: [x, y, z, theta, psi] with perfect guidance; depth_limit_true [m];
    thrust: actual per thruster [N]; thrust_excess: how far the commanded thrust exceeds
    the limit [N]; rod_tip_true: [forward, starboard, down] from the fork mouth [m].
    """

    t: float
    stage: Stage
    plant: np.ndarray
    plant_layout: StateLayout
    navigation: np.ndarray
    mothership_true: np.ndarray
    mothership_estimate: np.ndarray | None
    reference_true: np.ndarray
    depth_limit_true: float
    command: Command
    thrust: np.ndarray
    thrust_excess: float
    rod_tip_true: np.ndarray
    optical_confidence: float


def row(record: StepRecord) -> dict:
    """The timeseries row of one step (keys: `COLUMNS`; plain floats)."""
    layout, x, nav, cmd = record.plant_layout, record.plant, record.navigation, record.command
    ms, ref = record.mothership_true, record.reference_true
    ms_est = (
        np.full(ETA.size, np.nan)
        if record.mothership_estimate is None
        else record.mothership_estimate
    )
    values = {
        "t": record.t,
        "phase": cmd.phase.value,
        "stage": record.stage.value,
        **{name: x[layout[name]] for name in ETA_NAMES + NU_NAMES},
        **{f"est_{name}": nav[NAVIGATION[name]] for name in POSE_NAMES},
        **{f"ms_{name}": ms[ETA[name]] for name in _MOTHERSHIP},
        **{f"est_ms_{name}": ms_est[ETA[name]] for name in _MOTHERSHIP},
        **{f"ref_{name}": ref[POSE[name]] for name in ("x", "y", "z", "psi")},
        **dict(zip(INPUT_NAMES, cmd.tau_end, strict=True)),
        **{f"T{i + 1}": value for i, value in enumerate(record.thrust)},
        "slack": float(np.max(cmd.slack)) if np.size(cmd.slack) else 0.0,
        "solve_ms": cmd.solve_ms,
        "solver_ok": cmd.ok,
        "constraint_violation": record.thrust_excess,
        "depth_violation_m": float(max(0.0, x[layout["z"]] - record.depth_limit_true)),
        "rel_x_m": record.rod_tip_true[0],
        "rel_y_m": record.rod_tip_true[1],
        "rel_height_m": -record.rod_tip_true[2],
        "optical_confidence": record.optical_confidence,
    }
    ordered = {name: values[name] for name in columns(len(record.thrust))}
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in ordered.items()}


@dataclass
class MissionResult:
    """Outcome of one run; `rows` are the timeseries (see `columns`), one per control step."""

    controller: str
    seed: int
    success: bool = False
    failure_cause: str | None = None
    docking_time_s: float | None = None
    phase_switch_time_s: float | None = None
    events: list[dict] = field(default_factory=list)
    rows: list[dict] = field(default_factory=list)
    wall_time_s: float = 0.0
    solver_failures: int = 0
    estimator: dict = field(default_factory=dict)
    interrupted: bool = False
    error: str | None = None  # the one-line message of a mid-run exception, if any

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.rows])

    def timeseries(self) -> dict[str, np.ndarray]:
        return {name: self.column(name) for name in self.rows[0]} if self.rows else {}


def plain(value):
    """A JSON-safe copy of an event detail value (enums by value, tuples as lists)."""
    if hasattr(value, "value"):
        return value.value
    if isinstance(value, tuple):
        return [float(v) for v in value]
    if isinstance(value, np.floating):
        return float(value)
    return value
