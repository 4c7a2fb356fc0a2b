"""Metrics of one docking run, as written to ``metrics.json`` (compare docs/paper.md §9, Table 2).

The errors are the earth-frame x, y, depth and heading differences UUV minus reference (the
docking point plus the approach offset), the heading error wrapped to [-pi, pi).

* convergence time: the first time after which |error| stays within the band
  (`MetricBands`, the scenario's ``metrics:``; the paper's 0.5 m for x, y, z and 2 deg for
  psi by default) for the rest of the run, on the run's clock (column ``t``),
  linearly interpolated between the last sample outside and the first inside; ``t[0]`` if
  the error never leaves the band, None if it is outside at the last sample.
* overshoot: the largest |error| from the first sample inside the band on (for psi, which
  starts at zero error, the largest heading error of the run); None if never inside.
* overshoot past target (an extra key): the classic measure, the largest excursion beyond
  the reference on the far side of the initial error (0 without a crossing); for psi on
  the continuous heading error (`continuous_heading`), so the +-180 deg wrap is no crossing.
* terminal error: the RMS error over the window (`MetricBands.terminal_window_s`) before
  docking contact (or before the last sample if the run never docks), time-weighted
  (trapezoidal), so mixed step sizes count by duration; against the reference with perfect
  guidance (``terminal_error``, the truth) and against the reference the controller tracked
  (``terminal_error_tracked``).
* saturation (`saturation_metrics`): per thruster, the time its command is at a limit and
  the peak share of its limit it delivered; the time any unit is at a limit.
* solver failures (`solver_failure_metrics`): the failed controller steps per status word
  (`controller.step_diagnosis.SolveStatus`) and the first failure's time and status, from
  the run's ``solver_failure`` events.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uuv_casadi.frames import wrap_angle
from uuv_casadi.mission.state_machine import MetricBands

AXES = ("x", "y", "z", "psi")
REQUIRED = ("t", *AXES, *(f"ref_{a}" for a in AXES), "solve_ms", "constraint_violation")
#: The bands of `compute_metrics` when none are given: the paper scenario's.
PAPER_BANDS = MetricBands()


def tracking_errors(ts: Mapping[str, np.ndarray], prefix: str = "ref_") -> dict[str, np.ndarray]:
    """UUV-minus-reference errors per axis: x, y, z (m), psi (rad, wrapped), against the
    reference with perfect guidance (``ref_*``) or another (``trk_*``: the one tracked)."""
    errors = {a: np.asarray(ts[a], float) - np.asarray(ts[f"{prefix}{a}"], float) for a in AXES}
    errors["psi"] = np.atleast_1d(wrap_angle(errors["psi"]))
    return errors


def convergence_time(t: np.ndarray, error: np.ndarray, band: float) -> float | None:
    """First time after which |error| <= band until the end (s); None if it never settles."""
    size = np.abs(error)
    outside = np.flatnonzero(size > band)
    if outside.size == 0:
        return float(t[0])
    k = int(outside[-1])
    if k == len(t) - 1:
        return None
    fraction = (size[k] - band) / (size[k] - size[k + 1])
    return float(t[k] + fraction * (t[k + 1] - t[k]))


def overshoot(error: np.ndarray, band: float) -> float | None:
    """Largest |error| from its first entry into the band on; None if it never enters."""
    size = np.abs(error)
    inside = np.flatnonzero(size <= band)
    return None if inside.size == 0 else float(size[inside[0] :].max())


def overshoot_past_target(error: np.ndarray) -> float:
    """Classic overshoot: the largest excursion beyond zero error on the side opposite to the
    initial error, after the error first changes sign (0 if it never crosses). Unlike
    `overshoot`, an approach from outside the band that settles without crossing scores 0."""
    error = np.asarray(error, dtype=float)
    start = np.sign(error[0])
    if start == 0:
        return float(np.abs(error).max())
    crossed = np.flatnonzero(np.sign(error) == -start)
    return 0.0 if crossed.size == 0 else float((-start * error[crossed[0] :]).max())


def continuous_heading(error: np.ndarray) -> np.ndarray:
    """A wrapped heading error (rad) made continuous (the +-pi wrap is not a crossing) and
    measured from the turn the run ends on: a heading that starts 180 deg off and turns
    either way to the target never 'crosses' it at the wrap."""
    unwrapped = np.unwrap(np.asarray(error, dtype=float))
    return unwrapped - 2.0 * math.pi * round(float(unwrapped[-1]) / (2.0 * math.pi))


def terminal_rms(t: np.ndarray, error: np.ndarray, end_s: float, window_s: float) -> float:
    """Time-weighted RMS of `error` over [end_s - window_s, end_s]."""
    mask = (t >= end_s - window_s) & (t <= end_s)
    tw, ew = t[mask], np.asarray(error)[mask]
    if tw.size == 0:
        raise ValueError(f"no samples in the terminal window ending at t = {end_s} s")
    if tw.size == 1 or tw[-1] == tw[0]:
        return float(np.sqrt(np.mean(ew**2)))
    square = ew**2
    integral = np.sum(0.5 * (square[1:] + square[:-1]) * np.diff(tw))
    return float(np.sqrt(integral / (tw[-1] - tw[0])))


def _number(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def _solve_stats(solve_ms: np.ndarray) -> dict[str, float | None]:
    done = solve_ms[np.isfinite(solve_ms)]
    if done.size == 0:
        return {"median": None, "p99": None, "max": None}
    return {
        "median": float(np.median(done)),
        "p99": float(np.percentile(done, 99.0)),
        "max": float(done.max()),
    }


def _iteration_stats(iterations) -> dict[str, float | None]:
    """Median and largest QP iterations per solve (None where the controller does not
    report them: NaN in the column, or no column)."""
    done = np.asarray([] if iterations is None else iterations, dtype=float)
    done = done[np.isfinite(done)]
    if done.size == 0:
        return {"median": None, "max": None}
    return {"median": float(np.median(done)), "max": float(done.max())}


def compute_metrics(
    ts: Mapping[str, np.ndarray],
    *,
    success: bool,
    failure_cause: str | None,
    docking_time_s: float | None,
    phase_switch_time_s: float | None,
    wall_time_s: float,
    bands: MetricBands = PAPER_BANDS,
) -> dict[str, Any]:
    """The metrics of one run as plain, JSON-serialisable Python values (None for null).

    `ts` holds equal-length columns: t (s), x, y, z (m), psi (rad) of the UUV truth, the
    same with a ``ref_`` prefix, solve_ms (NaN where no solve happened),
    constraint_violation (>= 0) and optionally qp_iterations (NaN where not reported).
    `bands` are the scenario's (``metrics:``; the default is the paper's). Beyond the
    paper's Table-2 figures, x/z overshoot and z terminal error are included.
    """
    missing = [c for c in REQUIRED if c not in ts]
    if missing:
        raise ValueError(f"timeseries lacks column(s) {', '.join(missing)}")
    t = np.asarray(ts["t"], dtype=float)
    if t.ndim != 1 or t.size == 0 or any(np.shape(ts[c]) != t.shape for c in REQUIRED):
        raise ValueError("timeseries columns must be non-empty 1-D arrays of equal length")
    errors = tracking_errors(ts)
    end_s = t[-1] if docking_time_s is None else docking_time_s
    scale = {a: (math.degrees(1.0) if a == "psi" else 1.0) for a in AXES}
    unit = {a: ("psi_deg" if a == "psi" else f"{a}_m") for a in AXES}
    window = bands.terminal_window_s
    violation = np.asarray(ts["constraint_violation"], dtype=float)
    violation = violation[np.isfinite(violation)]
    return {
        "success": bool(success),
        "failure_cause": failure_cause,
        "docking_time_s": _number(docking_time_s),
        "phase_switch_time_s": _number(phase_switch_time_s),
        "overshoot": {
            unit[a]: _number(_scaled(overshoot(errors[a], bands.band(a)), scale[a])) for a in AXES
        },
        "overshoot_past_target": {
            unit[a]: _number(
                scale[a]
                * overshoot_past_target(continuous_heading(errors[a]) if a == "psi" else errors[a])
            )
            for a in AXES
        },
        "convergence_time_s": {
            a: _number(convergence_time(t, errors[a], bands.band(a))) for a in AXES
        },
        "terminal_error": {
            unit[a]: _number(scale[a] * terminal_rms(t, errors[a], end_s, window)) for a in AXES
        },
        "terminal_error_tracked": _tracked_terminal(ts, t, end_s, window, scale, unit),
        "max_constraint_violation": float(violation.max()) if violation.size else 0.0,
        "solve_time_ms": _solve_stats(np.asarray(ts["solve_ms"], dtype=float)),
        "qp_iterations": _iteration_stats(ts.get("qp_iterations")),
        "wall_time_s": float(wall_time_s),
    }


def _tracked_terminal(ts, t, end_s, window, scale, unit) -> dict[str, float | None] | None:
    """Terminal errors against the reference the controller tracked (``trk_*``, from its
    estimate of the mother ship): small here and large in `terminal_error` (the truth)
    means the guidance, not the controller, failed. None without those columns."""
    if not all(f"trk_{a}" in ts for a in AXES):
        return None
    tracked = tracking_errors(ts, "trk_")
    out = {}
    for a in AXES:
        finite = np.isfinite(tracked[a])
        value = (
            terminal_rms(t[finite], tracked[a][finite], end_s, window)
            if np.any(finite & (t >= end_s - window) & (t <= end_s))
            else None
        )
        out[unit[a]] = _number(None if value is None else scale[a] * value)
    return out


#: Attitude figures skip the start, where the vehicle is released from rest [s].
ATTITUDE_SETTLE_S = 10.0


def attitude_metrics(
    ts: Mapping[str, np.ndarray],
    limits_deg: Mapping[str, float | None],
    after_s: float = ATTITUDE_SETTLE_S,
) -> dict[str, dict[str, float | None]]:
    """Roll and pitch (``phi``, ``theta``, rad) after the first `after_s` seconds: max and
    95th-percentile |angle| [deg] and the time spent beyond `limits_deg[axis]` [s] (None
    without a limit), the time weighted by the sample spacing."""
    t = np.asarray(ts["t"], dtype=float)
    keep = t >= t[0] + after_s
    spacing = np.diff(t, append=t[-1])[keep] if t.size else t
    out = {}
    for axis, name in (("phi", "roll"), ("theta", "pitch")):
        angle = np.degrees(np.abs(np.asarray(ts[axis], dtype=float)))[keep]
        angle = angle[np.isfinite(angle)] if angle.size else angle
        limit = limits_deg.get(name)
        out[name] = {
            "max_deg": float(angle.max()) if angle.size else None,
            "p95_deg": float(np.percentile(angle, 95)) if angle.size else None,
            "time_above_limit_s": (
                None if limit is None or angle.size != spacing.size
                else float(spacing[angle > limit].sum())
            ),
        }  # fmt: skip
    return out


#: A command within this share of its limit counts as at the limit (relative).
AT_LIMIT = 1e-6


def saturation_metrics(
    t: np.ndarray,
    commanded_N: np.ndarray,
    delivered_N: np.ndarray,
    lower_N: np.ndarray,
    upper_N: np.ndarray,
    names: Sequence[str],
) -> dict[str, Any]:
    """How hard each thruster worked: per unit (by `names`, the vehicle file's) the time its
    command is at a limit [s] and the peak share of its limit it delivered, and the time
    any unit is at a limit (``saturated_s``) and the largest share (``peak_thrust_share``).

    `commanded_N` and `delivered_N` are (samples x units) [N]: the thrust each unit is
    commanded (the controller's forces allocated, before the plant clips them at
    `lower_N`, `upper_N`) and the thrust it gives (after its lag and thrust map). A command
    at or beyond ``limit * (1 - AT_LIMIT)`` of its sign's limit is at the limit; the
    command holds from its sample to the next, so sample k counts ``t[k+1] - t[k]`` (the
    last sample counts nothing). The share is |thrust| over the limit of its sign (1: the
    unit gave all it has; above 1 only while the lag overshoots). NaN samples (no command,
    no state) count as neither."""
    t = np.asarray(t, dtype=float)
    commanded = np.asarray(commanded_N, dtype=float).reshape(t.size, -1)
    delivered = np.asarray(delivered_N, dtype=float).reshape(t.size, -1)
    upper = np.asarray(upper_N, dtype=float)
    reverse = -np.asarray(lower_N, dtype=float)
    spacing = np.diff(t, append=t[-1]) if t.size else t
    with np.errstate(invalid="ignore"):
        at_limit = (commanded >= upper * (1.0 - AT_LIMIT)) | (
            commanded <= -reverse * (1.0 - AT_LIMIT)
        )
        share = np.where(delivered >= 0.0, delivered / upper, -delivered / reverse)
    share = np.where(np.isfinite(share), share, -np.inf)
    peaks = share.max(axis=0, initial=-np.inf)
    units = {
        name: {
            "time_at_limit_s": float(spacing[at_limit[:, i]].sum()),
            "peak_share": _number(float(peaks[i])),
        }
        for i, name in enumerate(names)
    }
    peak = float(peaks.max(initial=-np.inf))
    return {
        "saturated_s": float(spacing[at_limit.any(axis=1)].sum()),
        "peak_thrust_share": _number(peak),
        "thrusters": units,
    }


def solver_failure_metrics(events: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """metrics.json's ``solver_failure_statuses`` (failed steps per status word; {} for a
    run without failures) and ``first_solver_failure`` ({"t_s", "status"} of the first
    failed step [s], or None), from the ``solver_failure`` events (one per run of
    consecutive failures, with its ``steps``)."""
    runs = [e for e in events if e.get("kind") == "solver_failure"]
    counts: dict[str, int] = {}
    for run in runs:
        counts[run["status"]] = counts.get(run["status"], 0) + int(run["steps"])
    first = min(runs, key=lambda e: e["t"], default=None)
    return {
        "solver_failure_statuses": counts,
        "first_solver_failure": None
        if first is None
        else {"t_s": float(first["t"]), "status": first["status"]},
    }


def _scaled(value: float | None, scale: float) -> float | None:
    return None if value is None else value * scale


def write_metrics(path: str | Path, metrics: Mapping[str, Any]) -> Path:
    """Write `metrics` as indented JSON (strict: no NaN) to `path`; return the path."""
    path = Path(path)
    path.write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    return path
