"""One campaign trial: its parameters, its scenario, and a run that never raises.

A trial is reproducible from (campaign seed, trial index) alone: its parameters come from
``numpy.random.default_rng(SeedSequence([seed, index]))``, whichever worker runs it and in
whichever order. The generator first draws the mission seed, then one uniform number per
sampled quantity in the fixed order of `_SLOTS`, whether that quantity is varied or not, so
varying one more quantity leaves the others' values unchanged. A ``model_error`` group g
draws its multipliers from the trial's child stream ``SeedSequence([seed, index],
spawn_key=(33, g))``: the other axes' draws and the other groups' are the same with or
without it, and a group's draws u give 1 - e + 2 e u at every level e of a robustness
sweep (common random numbers). A drawn multiplier is rounded to `ERROR_DIGITS`
significant digits; the rounded value is what is flown and what the row records. A
``thruster_failure`` draws its unit, time (and share) from the child stream
``SeedSequence([seed, index], spawn_key=(FAILURE_STREAM,))`` alike; the row records them
(`FAILURE_COLUMNS`) and the trial flies them as one more ``faults:`` entry.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uuv_casadi.campaign.shipment import Shipment, unpack
from uuv_casadi.errors import ConfigError, UserError
from uuv_casadi.fieldlog.recorder import McapRecorder
from uuv_casadi.model.mothership_motion import (
    MothershipMotionConfig,
    MotionKind,
    SinusoidalHeave,
)
from uuv_casadi.reporting import mission_metrics
from uuv_casadi.scenario import Scenario, load_scenario
from uuv_casadi.scenario.faults import FaultConfig, FaultKind, FaultSince
from uuv_casadi.scenario.plant_truth import (
    PlantConfig,
    PlantTruth,
    ThrusterError,
    ThrustersError,
    check_plant_step,
    flown_vehicle,
    resolve_plant,
)
from uuv_casadi.scenario.sampling import CampaignConfig, Range
from uuv_casadi.scenario.settings import speed_through_water
from uuv_casadi.simulation.log import MissionResult
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

# (parameter name, campaign section, key in the section): the fixed order of the uniforms.
_SLOTS: tuple[tuple[str, str, str], ...] = (
    ("current_direction_deg", "current", "direction_deg"),
    ("current_speed_kn", "current", "speed_kn"),
    ("heave_amplitude_m", "mothership_heave", "amplitude_m"),
    ("heave_period_s", "mothership_heave", "period_s"),
    ("heave_phase_rad", "mothership_heave", "phase_rad"),
    ("start_dx_m", "uuv_start_offset", "x_m"),
    ("start_dy_m", "uuv_start_offset", "y_m"),
    ("start_ddepth_m", "uuv_start_offset", "depth_m"),
    ("start_dheading_deg", "uuv_start_offset", "heading_deg"),
    ("usbl_noise_scale", "noise_scale", "usbl"),
    ("optical_noise_scale", "noise_scale", "optical"),
    ("nav_noise_scale", "noise_scale", "navigation"),
    ("usbl_dropout_prob", "", "usbl_dropout_prob"),
    ("optical_fault_rate_hz", "optical_faults", "rate_hz"),
    ("optical_fault_size_m", "optical_faults", "size_m"),
    ("optical_fault_duration_s", "optical_faults", "duration_s"),
)
#: The ``model_error`` groups, group g in this order: (campaign key, row column and
#: `PlantConfig` key, entries drawn; None: one per thruster, in the vehicle file's order).
ERROR_GROUPS: tuple[tuple[str, str, int | None], ...] = (
    ("mass", "mass_scale", 1),
    ("inertia", "inertia_scale", 3),
    ("added_mass", "added_mass_scale", 6),
    ("linear_damping", "linear_damping_scale", 6),
    ("quadratic_damping", "quadratic_damping_scale", 6),
    ("thruster_efficiency", "thruster_efficiency", None),
    ("net_buoyancy_pct", "net_buoyancy_pct", 1),
)
ERROR_COLUMNS = tuple(column for _, column, _ in ERROR_GROUPS)
ERROR_STREAM = 33  # the first entry of a model-error group's spawn key
FAILURE_STREAM = 34  # the spawn key of the thruster-failure draw
#: A thruster failure's row columns: the unit (None in a header without the vehicle's
#: names), kind, time [s], what the time counts from, the share delivered (degraded).
FAILURE_COLUMNS = ("fault_unit", "fault_kind", "fault_t_s", "fault_since", "fault_share")
ERROR_DIGITS = 6
MAX_SEED = 2**31 - 1
TRAJECTORY_POINTS = 400  # samples kept of a failed trial's trajectory
RESULT_FIELDS = (
    "success", "failure_cause", "docking_time_s", "phase_switch_time_s",
    "terminal_error_x_m", "terminal_error_y_m", "terminal_error_psi_deg",
    "overshoot_y_m", "overshoot_psi_deg", "max_roll_deg", "max_pitch_deg",
    "saturated_s", "peak_thrust_share", "solve_ms_median", "solve_ms_p99", "solver_failures",
    "fixes_rejected", "nis_per_dof_mean", "nis_above_95", "simulated_s", "wall_time_s", "error",
)  # fmt: skip


def _range(campaign: CampaignConfig, section: str, key: str) -> Range | None:
    owner = campaign if not section else getattr(campaign, section)
    return None if owner is None else getattr(owner, key)


def trial_parameters(
    campaign: CampaignConfig, index: int, thrusters: int | Sequence[str] | None = None
) -> dict[str, Any]:
    """The plain (JSON-safe) parameters of trial `index`: only the quantities the campaign
    varies, plus ``trial``, ``mission_seed`` and, for a named current set, ``condition``
    (the index into the set). A ``model_error`` group is one column (`ERROR_GROUPS`): one
    number, or the multipliers per DOF or unit separated by spaces; `thrusters` is the
    vehicle's unit count or its units' names, without which ``thruster_efficiency`` (and
    a ``thruster_failure`` over all units' ``fault_unit``) is None (a header)."""
    if index < 0:
        raise ValueError(f"expected a trial index >= 0, got {index}")
    rng = np.random.default_rng(np.random.SeedSequence([campaign.seed, index]))
    params: dict[str, Any] = {"trial": int(index), "mission_seed": int(rng.integers(MAX_SEED))}
    uniforms = rng.random(len(_SLOTS))
    conditions = None if campaign.current is None else campaign.current.conditions
    if conditions is not None:
        condition = index % len(conditions)
        direction, speed = conditions[condition]
        params.update(condition=condition, current_direction_deg=direction, current_speed_kn=speed)
    for (name, section, key), u in zip(_SLOTS, uniforms, strict=True):
        bounds = _range(campaign, section, key)
        if bounds is None or name in params:
            continue
        lo, hi = bounds
        params[name] = float(lo + u * (hi - lo))
    if "current_direction_deg" in params:
        params["current_direction_deg"] = float(params["current_direction_deg"]) % 360.0
    if campaign.mothership_heave is not None:
        params["heave_mean_depth_m"] = float(campaign.mothership_heave.mean_depth_m)
    names = None if thrusters is None or isinstance(thrusters, int) else tuple(thrusters)
    count = len(names) if names is not None else thrusters
    params.update(_model_error(campaign, index, count))
    params.update(_thruster_failure(campaign, index, names))
    return params


def _thruster_failure(
    campaign: CampaignConfig, index: int, names: tuple[str, ...] | None
) -> dict[str, Any]:
    """The trial's drawn thruster fault (`FAILURE_COLUMNS`; module docstring)."""
    failure = campaign.thruster_failure
    if failure is None:
        return {}
    stream = np.random.SeedSequence([campaign.seed, index], spawn_key=(FAILURE_STREAM,))
    u_unit, u_time, u_share = np.random.default_rng(stream).random(3)
    units = names if failure.units == "all" else failure.units
    lo, hi = failure.t_s
    drawn: dict[str, Any] = {
        "fault_unit": None
        if units is None
        else units[min(int(u_unit * len(units)), len(units) - 1)],
        "fault_kind": failure.kind.value,
        "fault_t_s": float(f"{lo + u_time * (hi - lo):.{ERROR_DIGITS}g}"),
        "fault_since": failure.since.value,
        "fault_share": None,
    }
    if failure.share is not None:
        a, b = failure.share
        drawn["fault_share"] = float(f"{a + u_share * (b - a):.{ERROR_DIGITS}g}")
    return drawn


def trial_fault(params: dict[str, Any]) -> FaultConfig | None:
    """The ``faults:`` entry of a trial's drawn thruster failure (None without one)."""
    if "fault_kind" not in params:
        return None
    if params.get("fault_unit") in (None, ""):  # a header's parameters, never flown
        raise ValueError("fault_unit: not drawn (give trial_parameters the thruster names)")
    share = params.get("fault_share")
    return FaultConfig(
        t_s=float(params["fault_t_s"]),
        thruster=str(params["fault_unit"]),
        kind=FaultKind(params["fault_kind"]),
        share=None if share in (None, "") else float(share),
        since=FaultSince(params["fault_since"]),
    )


def _model_error(campaign: CampaignConfig, index: int, thrusters: int | None) -> dict[str, Any]:
    """The trial's drawn model-error columns (module docstring)."""
    sampling = campaign.model_error
    if sampling is None:
        return {}
    drawn: dict[str, Any] = {}
    for g, (key, column, entries) in enumerate(ERROR_GROUPS):
        bounds = getattr(sampling, key)
        count = thrusters if entries is None else entries
        if bounds is None:
            continue
        if count is None:
            drawn[column] = None
            continue
        stream = np.random.SeedSequence([campaign.seed, index], spawn_key=(ERROR_STREAM, g))
        lo, hi = bounds
        values = [
            float(f"{lo + u * (hi - lo):.{ERROR_DIGITS}g}")
            for u in np.random.default_rng(stream).random(count)
        ]
        drawn[column] = (
            values[0] if entries == 1 else " ".join(f"{v:.{ERROR_DIGITS}g}" for v in values)
        )
    return drawn


def drawn_values(value: Any) -> tuple[float, ...]:
    """A model-error column's multipliers (a number, or numbers separated by spaces)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (float(value),)
    return tuple(float(v) for v in str(value).split())


def error_config(params: dict[str, Any], thruster_names: list[str]) -> PlantConfig | None:
    """The `PlantConfig` of a trial's model-error columns (None without any): the errors
    `plant_truth` applies, per group."""
    stated = {c: params[c] for c in ERROR_COLUMNS if c in params}
    if not stated:
        return None
    missing = [c for c, v in stated.items() if v is None or v == ""]
    if missing:  # a header's parameters (no thruster count), never flown as the model
        raise ValueError(f"{missing[0]}: not drawn (give trial_parameters the thruster count)")
    groups: dict[str, Any] = {}
    for column, value in stated.items():
        values = drawn_values(value)
        if column == "thruster_efficiency":
            if len(values) != len(thruster_names):
                raise ValueError(
                    f"thruster_efficiency: expected {len(thruster_names)} values (one per "
                    f"thruster), got {len(values)}"
                )
            units = {
                n: ThrusterError(efficiency=k) for n, k in zip(thruster_names, values, strict=True)
            }
            groups["thrusters"] = ThrustersError(units=units)
        else:
            groups[column] = values[0] if len(values) == 1 else values
    return PlantConfig(**groups)


def trial_plant(scenario: Scenario, params: dict[str, Any]) -> PlantTruth | None:
    """The plant trial `params` flies: the scenario's (`scenario.plant`, None: the model)
    with the drawn model errors applied on top (by `plant_truth.resolve_plant`, to the
    vehicle the scenario flies, so the errors multiply a ``plant:`` section's; its dead
    bands and file stay). Raises a `ConfigError` for a drawn plant that cannot be flown."""
    names = [u.name for u in scenario.vehicle.thrusters.units]
    config = error_config(params, names)
    if config is None:
        return scenario.plant
    source, settings = str(scenario.path), scenario.settings
    try:
        drawn = resolve_plant(config, flown_vehicle(scenario), source, scenario.path.parent)
        assert drawn is not None
        speed = speed_through_water(settings)
        check_plant_step(drawn, source, settings.simulation.plant_step_s, speed)
    except ConfigError as exc:  # a draw, not a key of the file: say which group drew it
        group = exc.key.removeprefix("plant.").removesuffix("_scale")
        raise ConfigError(
            source, "campaign.model_error", f"the drawn {group}: {exc.expected}"
        ) from None
    stated = scenario.plant
    if stated is None:
        return drawn
    return PlantTruth(drawn.vehicle, stated.dead_band_N, stated.source)


def trial_scenario(scenario: Scenario, params: dict[str, Any]) -> tuple[Scenario, int]:
    """(the scenario with the trial's settings applied, the trial's mission seed).

    The parameters are those of `trial_parameters`; a key left out keeps the scenario's
    value.
    """
    settings = scenario.settings
    sim, sensors = settings.simulation, settings.sensors
    replace = dataclasses.replace
    if "current_direction_deg" in params:
        sim = replace(
            sim,
            current=replace(
                sim.current,
                direction_deg=float(params["current_direction_deg"]),
                speed_kn=float(params["current_speed_kn"]),
            ),
        )
    if "heave_amplitude_m" in params:
        sim = replace(sim, mothership_motion=_heave(sim.mothership_motion, params))
    start = sim.uuv_start
    position = list(start.position_m)
    for axis, name in enumerate(("start_dx_m", "start_dy_m", "start_ddepth_m")):
        position[axis] += float(params.get(name, 0.0))
    heading = start.heading_deg + float(params.get("start_dheading_deg", 0.0))
    sim = replace(sim, uuv_start=replace(start, position_m=tuple(position), heading_deg=heading))
    usbl, optical, nav = sensors.usbl, sensors.optical, sensors.navigation
    if "usbl_noise_scale" in params:
        k = float(params["usbl_noise_scale"])
        usbl = replace(usbl, noise_base_m=k * usbl.noise_base_m, noise_per_m=k * usbl.noise_per_m)
    if "usbl_dropout_prob" in params:
        usbl = replace(usbl, dropout_prob=float(params["usbl_dropout_prob"]))
    if "optical_noise_scale" in params:
        k = float(params["optical_noise_scale"])
        optical = replace(
            optical, noise_m=k * optical.noise_m, heading_noise_deg=k * optical.heading_noise_deg
        )
    faults = {
        "optical_fault_rate_hz": "outlier_rate_hz",
        "optical_fault_size_m": "outlier_size_m",
        "optical_fault_duration_s": "outlier_duration_s",
    }
    optical = replace(optical, **{f: float(params[p]) for p, f in faults.items() if p in params})
    if "nav_noise_scale" in params:
        k = float(params["nav_noise_scale"])
        nav = replace(nav, **{f.name: k * getattr(nav, f.name) for f in dataclasses.fields(nav)})
    sensors = replace(sensors, usbl=usbl, optical=optical, navigation=nav)
    settings = replace(settings, simulation=sim, sensors=sensors)
    fault = trial_fault(params)
    if fault is not None:
        settings = replace(settings, faults=(*settings.faults, fault))
    trial = replace(scenario, settings=settings)
    if any(c in params for c in ERROR_COLUMNS):
        trial = replace(trial, plant=trial_plant(trial, params))
    return trial, int(params["mission_seed"])


def _heave(motion: MothershipMotionConfig, params: dict[str, Any]) -> MothershipMotionConfig:
    """The mother-ship motion with the trial's heave law."""
    mean = float(params.get("heave_mean_depth_m", 12.0))
    amplitude = float(params["heave_amplitude_m"])
    period = float(params["heave_period_s"])
    phase = float(params["heave_phase_rad"])
    if motion.kind is MotionKind.DRIFTING:  # z = mean + A sin(...): the same law with phase + pi
        drifting = dataclasses.replace(
            motion.drifting,
            mean_depth_m=mean,
            amplitude_m=amplitude,
            period_s=period,
            phase_rad=math.fmod(phase + math.pi, 2.0 * math.pi),
        )
        return dataclasses.replace(motion, drifting=drifting)
    heave = SinusoidalHeave(mean, amplitude, period, phase)
    return dataclasses.replace(motion, prescribed=dataclasses.replace(motion.prescribed, z=heave))


def replay_scenario(
    scenario: Scenario, index: int, seed: int | None = None
) -> tuple[Scenario, int]:
    """(scenario, mission seed) of campaign trial `index`; `seed` overrides the campaign's.

    For ``uuv-casadi run CONFIG --trial I``: the same mission a campaign flies as trial I.
    """
    campaign = scenario.settings.campaign
    if campaign is None:
        raise UserError(f"{scenario.path}: no campaign: section (needed for a trial)")
    if seed is not None:
        campaign = dataclasses.replace(campaign, seed=seed)
    units = [unit.name for unit in scenario.vehicle.thrusters.units]
    return trial_scenario(scenario, trial_parameters(campaign, index, units))


def run_trial(
    source: Shipment | str | Path,
    index: int,
    controller: str,
    seed: int | None = None,
    record: str | None = None,
) -> dict[str, Any]:
    """Fly campaign trial `index` of a scenario with `controller`.

    `source` is a campaign's `Shipment` (what a Dask task gets: the resolved scenario and
    its compiled solvers, no paths) or a config path. Returns a flat, JSON-safe row:
    ``trial``, ``controller``, the trial's parameters, then `RESULT_FIELDS` (terminal
    errors in m and deg, solve times in ms, times in s). A failed trial also carries
    ``trajectory`` (the rod tip relative to the fork: t, rel_x_m, rel_y_m, rel_height_m,
    at most TRAJECTORY_POINTS samples). Never raises: an exception becomes a row whose
    ``error`` is its one-line message. `seed` overrides the campaign seed; `record` as for
    `fly` (the log's bytes under ``mcap``).
    """
    row: dict[str, Any] = {"trial": int(index), "controller": controller}
    started = time.perf_counter()
    try:
        base = unpack(source) if isinstance(source, Shipment) else load_scenario(source)
        campaign = base.settings.campaign
        if campaign is None:
            raise ValueError(f"{base.path}: no campaign: section")
        if seed is not None:
            campaign = dataclasses.replace(campaign, seed=seed)
        params = trial_parameters(campaign, index, [u.name for u in base.vehicle.thrusters.units])
        row.update(params)
        scenario, mission_seed = trial_scenario(base, params)
        row.update(fly(scenario, controller, mission_seed, record))
    except Exception as exc:  # recorded, never raised: one trial must not stop a campaign
        row.update(error_fields(exc, time.perf_counter() - started))
    return row


def fly(
    scenario: Scenario, controller: str, seed: int, record: str | None = None
) -> dict[str, Any]:
    """Fly `scenario` once with `controller` and mission seed `seed`: its `RESULT_FIELDS`,
    and a failed flight's ``trajectory`` (see `run_trial`). `record` ("failed" or "all"):
    the flight's MCAP log as bytes under ``mcap``, for every flight or for a failed one
    (flown again with the recorder: a flight is reproducible from its seed)."""
    if record not in (None, "failed", "all"):
        raise ValueError(f"record: expected failed or all, got {record!r}")
    result, log = _flight(scenario, controller, seed, record == "all")
    row = _result_fields(mission_metrics(scenario, result), result)
    if not result.success and result.rows:
        row["trajectory"] = _trajectory(result)
    if record == "failed" and not result.success:
        _, log = _flight(scenario, controller, seed, True)
    if log is not None:
        row["mcap"] = log
    return row


def _flight(
    scenario: Scenario, controller: str, seed: int, record: bool
) -> tuple[MissionResult, bytes | None]:
    """One flight, and with `record` its MCAP log's bytes (written to a temporary file)."""
    flown = build_controller(scenario, controller)
    try:
        if not record:
            return run_mission(scenario, flown, controller, seed), None
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "run.mcap"
            recorder = McapRecorder(path, scenario, controller, seed)
            try:
                result = run_mission(scenario, flown, controller, seed, observer=recorder)
            finally:
                recorder.close()
            if recorder.error:
                raise RuntimeError(f"the flight's MCAP log is incomplete: {recorder.error}")
            return result, path.read_bytes()
    finally:
        flown.close()


#: How a lost trial's ``error`` begins: its task, not the trial, failed (its worker died on
#: every attempt, the cluster lost its shipped data, or no worker was left), so it has no
#: result, it is not done, and a resume flies it again.
LOST = "lost: "
#: Dask's errors for a task its cluster lost, as campaigns before `LOST` recorded them.
_DASK_LOSSES = frozenset(
    {"FutureCancelledError", "CancelledError", "KilledWorker", "CommClosedError"}
)


def lost_fields(cause: str) -> dict[str, Any]:
    """The `RESULT_FIELDS` of a trial whose task was lost for `cause` (one line): not a
    success, ``error`` = `LOST` + cause."""
    fields: dict[str, Any] = {f: None for f in RESULT_FIELDS}
    fields.update(success=False, error=(LOST + " ".join(cause.split()))[:300])
    return fields


def is_lost(row: dict[str, Any]) -> bool:
    """Whether `row` records a lost task (no result: a resume reruns it) rather than a flown
    trial (a success, a failed mission, or an exception the trial itself raised)."""
    error = row.get("error")
    if not isinstance(error, str):
        return False
    return error.startswith(LOST) or error.split(":", 1)[0].strip() in _DASK_LOSSES


def error_fields(exc: BaseException, wall_time_s: float | None) -> dict[str, Any]:
    """The `RESULT_FIELDS` of a flight that raised `exc`: not a success, its one-line
    message as ``error``."""
    text = str(exc).strip().splitlines()
    fields: dict[str, Any] = {f: None for f in RESULT_FIELDS}
    fields.update(success=False, wall_time_s=wall_time_s)
    fields["error"] = f"{type(exc).__name__}: {text[0] if text else ''}"[:300]
    return fields


def _get(metrics: dict, *path: str) -> Any:
    value: Any = metrics
    for key in path:
        value = value.get(key) if isinstance(value, dict) else None
    return value


def _result_fields(metrics: dict, result: MissionResult) -> dict[str, Any]:
    return {
        "success": bool(metrics.get("success")),
        "failure_cause": metrics.get("failure_cause"),
        "docking_time_s": metrics.get("docking_time_s"),
        "phase_switch_time_s": metrics.get("phase_switch_time_s"),
        "terminal_error_x_m": _get(metrics, "terminal_error", "x_m"),
        "terminal_error_y_m": _get(metrics, "terminal_error", "y_m"),
        "terminal_error_psi_deg": _get(metrics, "terminal_error", "psi_deg"),
        "overshoot_y_m": _get(metrics, "overshoot", "y_m"),
        "overshoot_psi_deg": _get(metrics, "overshoot", "psi_deg"),
        "max_roll_deg": _get(metrics, "attitude", "roll", "max_deg"),
        "max_pitch_deg": _get(metrics, "attitude", "pitch", "max_deg"),
        "saturated_s": _get(metrics, "saturation", "saturated_s"),
        "peak_thrust_share": _get(metrics, "saturation", "peak_thrust_share"),
        "solve_ms_median": _get(metrics, "solve_time_ms", "median"),
        "solve_ms_p99": _get(metrics, "solve_time_ms", "p99"),
        "solver_failures": int(result.solver_failures),
        "fixes_rejected": int(result.estimator.get("rejected", 0)),
        "nis_per_dof_mean": _get(result.estimator, "consistency", "nis_per_dof_mean"),
        "nis_above_95": _get(result.estimator, "consistency", "nis_above_95"),
        "simulated_s": metrics.get("simulated_s"),
        "wall_time_s": float(result.wall_time_s),
        "error": None,
    }


def _trajectory(result: MissionResult) -> dict[str, list[float]]:
    ts = result.timeseries()
    n = len(ts["t"])
    keep = np.unique(np.linspace(0, n - 1, min(n, TRAJECTORY_POINTS)).round().astype(int))
    names = ("t", "rel_x_m", "rel_y_m", "rel_height_m")
    return {name: [round(float(v), 4) for v in np.asarray(ts[name], float)[keep]] for name in names}
