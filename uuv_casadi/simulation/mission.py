"""The docking mission, end to end: plant, mother ship, sensors, estimator, mission logic,
controller. Controllers act on estimates, never on the truth.

Per control period (the controller's own dt): the plant advances in one CasADi call that
returns its state on the sensor grid (`sensor_tick_s`); on that grid the USBL and optical
sensors see the truth and the estimator fuses their fixes. At the control instant the
mission logic reads the estimate (and the truth only for contact: rod in the fork, hull
collision), sets the phase and the vertical setpoint, and the controller computes the next
command from the navigation estimate and the predicted mother-ship pose.

Estimation. Fixes are relative positions; the estimator tracks the mother ship's earth-frame
position (fix + own navigation) with a constant-velocity model, which the mother ship obeys
far better than the relative position does while the UUV manoeuvres. Its heading comes from
optical fixes and, assumed here, from the acoustic link (each USBL fix carries the mother
ship's reported heading).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from uuv_casadi.guidance.estimator import RelativePoseEstimator
from uuv_casadi.guidance.sensors import (
    NavigationSensor,
    OpticalSensor,
    RelativeFix,
    UsblSensor,
    wrap_angle,
)
from uuv_casadi.mission.geometry import depth_limit, docking_reference, rod_tip_relative
from uuv_casadi.mission.state_machine import (
    TERMINAL_STAGES,
    MissionObservation,
    MissionStateMachine,
    Stage,
)
from uuv_casadi.model.current import CurrentProcess
from uuv_casadi.model.plant import build_plant
from uuv_casadi.model.thrusters import allocation_pinv
from uuv_casadi.scenario import Scenario
from uuv_casadi.simulation.plant_integrator import PlantIntegrator

USBL_HEADING_SIGMA_RAD = math.radians(1.0)  # assumed: reported heading over the acoustic link
OPTICAL_FRESH_S = 0.5  # an optical fix older than this counts as "no optical guidance"

COLUMNS = (
    "t", "phase", "stage",
    "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
    "est_x", "est_y", "est_z", "est_theta", "est_psi",
    "ms_x", "ms_y", "ms_z", "ms_psi", "est_ms_x", "est_ms_y", "est_ms_z", "est_ms_psi",
    "ref_x", "ref_y", "ref_z", "ref_psi",
    "tau_u", "tau_v", "tau_w", "tau_q", "tau_r",
    "T1", "T2", "T3", "T4", "T5", "T6",
    "slack", "solve_ms", "solver_ok", "constraint_violation", "depth_violation_m",
    "rel_x_m", "rel_y_m", "rel_height_m", "optical_confidence",
)  # fmt: skip


@dataclass
class MissionResult:
    """Outcome of one run; `rows` are the timeseries (see COLUMNS), one per control step."""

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

    def column(self, name: str) -> np.ndarray:
        return np.array([row[name] for row in self.rows])

    def timeseries(self) -> dict[str, np.ndarray]:
        return {name: self.column(name) for name in COLUMNS} if self.rows else {}


class _Estimate:
    """The mother ship as the UUV believes it: position, velocity, heading, heading rate."""

    def __init__(self, estimator: RelativePoseEstimator) -> None:
        self.filter = estimator
        self.last_optical_t = -math.inf
        self.last_optical_confidence = 0.0

    def fuse(self, fix: RelativeFix, sigma: float, own_eta: np.ndarray, heading_sigma=None) -> bool:
        """Map a relative fix to the earth frame with own navigation and fuse it."""
        absolute = dataclasses.replace(
            fix,
            rel_pos=np.asarray(fix.rel_pos) + own_eta[:3],
            rel_heading=None
            if fix.rel_heading is None
            else wrap_angle(fix.rel_heading + own_eta[5]),
        )
        return self.filter.update(absolute, sigma, heading_sigma)

    def pose_at(self, t_now: float, times: np.ndarray, fallback_psi: float) -> np.ndarray:
        """Predicted mother-ship poses (N x 6) at `times` (constant velocity / heading rate)."""
        f = self.filter
        tau = times - t_now
        pos = f.rel_pos[None, :] + tau[:, None] * f.rel_vel[None, :]
        if f.rel_heading is None:
            psi = np.full(len(times), fallback_psi)
        else:
            psi = f.rel_heading + tau * (f.rel_heading_rate or 0.0)
        zeros = np.zeros(len(times))
        return np.column_stack([pos, zeros, zeros, psi])


def run_mission(
    scenario: Scenario,
    controller,
    controller_name: str,
    seed: int | None = None,
    on_row: Callable[[dict], None] | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> MissionResult:
    """Fly one docking attempt. `on_row` receives each timeseries row as it is produced."""
    cfg = scenario.settings
    sim = cfg.simulation
    seed = sim.seed if seed is None else seed
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)]
    vehicle, ms_params = scenario.vehicle, scenario.mothership
    plant = build_plant(vehicle)
    integrator = PlantIntegrator(plant, sim.plant_step_s)
    pinv = allocation_pinv(vehicle.thrusters)
    current = CurrentProcess(sim.current, streams[0])
    current_ned = current.velocity()
    motion = sim.mothership_motion.build(sim.current.velocity_ned())
    usbl = UsblSensor(cfg.sensors.usbl, streams[1], ms_params.usbl_transponder_m)
    optical = OpticalSensor(
        cfg.sensors.optical, streams[2], vehicle.docking.camera_m, ms_params.light_array_m
    )
    nav = NavigationSensor(cfg.sensors.navigation, streams[3])
    estimate = _Estimate(RelativePoseEstimator(cfg.estimator))
    machine = MissionStateMachine(cfg.mission)
    result = MissionResult(controller=controller_name, seed=seed)

    start = sim.uuv_start
    x = np.zeros(plant.n_states)
    x[6:9] = start.position_m
    x[11] = math.radians(start.heading_deg)
    t = 0.0
    reference = _Reference(scenario)
    tick = sim.sensor_tick_s
    started = time.perf_counter()
    own = _own_navigation(nav, x)
    ctrl_cfg = cfg.controllers
    current_est = current_ned.copy() if ctrl_cfg.current_estimate else None
    try:
        while True:
            ms_true = motion.pose(t)
            if estimate.filter.initialised:
                obs, rel_true = _observe(scenario, x, ms_true, own, estimate, t)
                stage = machine.update(t, obs)
            else:
                stage = machine.stage
                rel_true = rod_tip_relative(_eta(x), ms_true, ms_params, vehicle)
                if t > cfg.mission.guidance_loss_limit_s:
                    stage = machine.update(t, _blind_observation(t))
            if stage in TERMINAL_STAGES or t >= sim.duration_s - 1e-9:
                break
            if result.phase_switch_time_s is None and machine.phase == "short":
                result.phase_switch_time_s = t
            controller.set_phase(machine.phase)
            spec = controller.next_spec
            times = t + spec.dt * np.arange(1, spec.horizon + 1)
            setpoint = machine.setpoint
            ref, limit, ms_pred = reference.build(t, times, setpoint, own, estimate)
            ref[4] = own[5] + np.angle(np.exp(1j * (ref[4] - own[5])))
            x10 = np.array(
                [own[6], own[7], own[8], own[10], own[11], own[0], own[1], own[2], own[4], own[5]]
            )
            lag = np.array(plant.forces(x)).ravel() if ctrl_cfg.rpm_feedback else None
            out = controller.step(
                x10, ref, np.minimum(limit, 1e6), float(ref[4, 0]), lag, current_est
            )
            thrust_start, thrust_end = pinv @ out.tau_start, pinv @ out.tau_end
            row = _row(
                t, machine, x, own, ms_true, ms_pred, out, plant, scenario, setpoint,
                reference.hold_depth, rel_true, estimate, pinv,
            )  # fmt: skip
            result.rows.append(row)
            if on_row:
                on_row(row)
            ticks = max(1, round(out.dt / tick))
            states = integrator.advance_grid(
                x, thrust_start, thrust_end, current_ned, out.dt, ticks
            )
            for k in range(ticks):
                t_k = t + (k + 1) * out.dt / ticks
                x_k = states[:, k]
                own = _own_navigation(nav, x_k)
                _sense(t_k, x_k, motion.pose(t_k), usbl, optical, estimate, own)
            x = states[:, -1]
            t += out.dt
            if not np.all(np.isfinite(x)):
                result.failure_cause = "diverged"
                break
            current_ned = current.step(out.dt)
            if current_est is not None:  # DVL: bottom track - water track, low-passed
                measured = current_ned + streams[4].normal(0.0, ctrl_cfg.current_noise_m_s, 3)
                measured[2] = 0.0
                current_est += (out.dt / ctrl_cfg.current_filter_s) * (measured - current_est)
            if on_progress:
                on_progress(t)
    except KeyboardInterrupt:
        result.interrupted = True
    result.wall_time_s = time.perf_counter() - started
    result.events = [
        {"t": e.t, "kind": e.kind, **{k: _plain(v) for k, v in e.detail.items()}}
        for e in machine.events
    ]
    result.success = machine.stage is Stage.DOCKED
    result.failure_cause = (
        machine.failure_cause
        or result.failure_cause
        or (None if result.success else ("interrupted" if result.interrupted else "not_docked"))
    )
    result.docking_time_s = t if result.success else None
    result.solver_failures = getattr(controller, "failures", 0)
    f = estimate.filter
    result.estimator = {
        "accepted": f.n_accepted,
        "rejected": f.n_rejected,
        "reacquired": f.n_reacquired,
    }
    return result


class _Reference:
    """The controller's reference over the horizon: the predicted docking point plus the
    mission's setpoint, with the depth hold (HOVER) and the approach governor."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.hold_depth: float | None = None
        self._gap: np.ndarray | None = None  # governed reference minus docking target [m]

    def build(self, t: float, times: np.ndarray, setpoint, own: np.ndarray, estimate):
        """(ref 5 x N, depth limit N, predicted mother-ship poses or None)."""
        vehicle, ms_params = self.scenario.vehicle, self.scenario.mothership
        mission = self.scenario.settings.mission
        if setpoint.hold_depth:
            self.hold_depth = own[2] if self.hold_depth is None else self.hold_depth
        else:
            self.hold_depth = None
        if not estimate.filter.initialised:  # no guidance yet: hold position
            hold = np.array([own[0], own[1], own[2], 0.0, own[5]])
            ref = np.tile(hold[:, None], (1, len(times)))
            return ref, np.full(len(times), np.inf), None
        ms_pred = estimate.pose_at(t, times, own[5])
        offset = setpoint.vertical_offset_m or 0.0
        ref = docking_reference(ms_pred, ms_params, vehicle, offset).T
        if self.hold_depth is not None:
            ref[2, :] = self.hold_depth
        speed = mission.approach_speed_m_s
        if speed is not None:
            if self._gap is None:
                now = estimate.pose_at(t, np.array([t]), own[5])
                self._gap = own[:3] - docking_reference(now, ms_params, vehicle, offset)[0, :3]
            tc = mission.approach_time_constant_s
            ref[:3] += governed_gap(self._gap, speed, times - t, tc)
            self._gap = governed_gap(self._gap, speed, times[:1] - t, tc)[:, 0]
        return ref, depth_limit(ms_pred, ms_params, vehicle), ms_pred


def governed_gap(
    gap: np.ndarray, speed: float, tau: np.ndarray, time_constant: float
) -> np.ndarray:
    """The reference's remaining offset from the target after tau [s] (3 x N).

    The gap shrinks along its own direction at `speed` [m/s] while it is longer than
    speed * time_constant, then decays exponentially with `time_constant` [s]: a smooth
    arrival, without the braking transient of a constant-speed reference.
    """
    norm = float(np.linalg.norm(gap))
    if norm == 0.0:
        return np.zeros((3, len(tau)))
    knee = speed * time_constant
    linear_time = max(0.0, (norm - knee) / speed)
    length = np.where(
        tau <= linear_time,
        norm - speed * tau,
        min(norm, knee) * np.exp(-(tau - linear_time) / time_constant),
    )
    return gap[:, None] * (length / norm)[None, :]


def _eta(x: np.ndarray) -> np.ndarray:
    return x[6:12]


def _nav_eta(x: np.ndarray) -> np.ndarray:
    return np.concatenate([x[6:12], x[0:6]])


def _own_navigation(nav: NavigationSensor, x: np.ndarray) -> np.ndarray:
    """INS/DVL/depth estimate [x, y, z, phi, theta, psi, u, v, w, p, q, r]."""
    return nav.measure(_nav_eta(x))


def _sense(t, x, ms_eta, usbl, optical, estimate: _Estimate, own) -> None:
    eta = _eta(x)
    estimate.filter.predict(t)
    fix = usbl.step(t, eta, ms_eta)
    if fix is not None:
        reported = wrap_angle(ms_eta[5] - own[5])  # heading over the acoustic link (assumed)
        fix = dataclasses.replace(fix, rel_heading=reported)
        estimate.fuse(fix, usbl.sigma_m(fix), own, USBL_HEADING_SIGMA_RAD)
    fix = optical.step(t, eta, ms_eta)
    if fix is not None:
        estimate.fuse(fix, optical.sigma_m(fix), own)
        estimate.last_optical_t = t
        estimate.last_optical_confidence = fix.confidence


def _observe(scenario, x, ms_true, own, estimate: _Estimate, t):
    """The mission's observation (estimated geometry; contact from the truth)."""
    vehicle, ms_params = scenario.vehicle, scenario.mothership
    ms_est = estimate.pose_at(t, np.array([t]), own[5])[0]
    rel = rod_tip_relative(own[:6], ms_est, ms_params, vehicle)
    rel_true = rod_tip_relative(_eta(x), ms_true, ms_params, vehicle)
    tol = scenario.settings.mission.success_xy_m
    below_mouth = rel_true[2] >= 0.0
    in_fork = below_mouth and abs(rel_true[0]) < tol and abs(rel_true[1]) < tol
    over_hull = (
        abs(rel_true[0]) < ms_params.length_m / 2 and abs(rel_true[1]) < ms_params.diameter_m / 2
    )
    fresh = t - estimate.last_optical_t <= OPTICAL_FRESH_S
    last_fix = estimate.filter.last_fix_time
    obs = MissionObservation(
        rel_xy_error_m=(float(rel[0]), float(rel[1])),
        rel_height_m=float(-rel[2]),
        ms_vertical_speed_m_s=float(estimate.filter.rel_vel[2]),
        optical_confidence=estimate.last_optical_confidence if fresh else 0.0,
        time_since_fix_s=float(t - last_fix) if last_fix is not None else float(t),
        rod_in_fork=bool(in_fork),
        hull_collision=bool(below_mouth and over_hull and not in_fork),
    )
    return obs, rel_true


def _blind_observation(t: float) -> MissionObservation:
    return MissionObservation((math.inf, math.inf), math.inf, 0.0, 0.0, t)


def _row(t, machine, x, own, ms_true, ms_pred, out, plant, scenario, setpoint,
         hold_depth, rel_true, estimate, pinv) -> dict:  # fmt: skip
    vehicle, ms_params = scenario.vehicle, scenario.mothership
    offset = setpoint.vertical_offset_m or 0.0
    ref_true = docking_reference(ms_true[None, :], ms_params, vehicle, offset)[0]
    if hold_depth is not None:
        ref_true[2] = hold_depth
    thrust = np.array(plant.thrust(x)).ravel()
    commanded = pinv @ out.tau_end
    limit_true = depth_limit(ms_true[None, :], ms_params, vehicle)[0]
    ms_est = ms_pred[0] if ms_pred is not None else np.full(6, np.nan)
    row = {
        "t": t, "phase": out.phase, "stage": machine.stage.value,
        **dict(zip(("x", "y", "z", "phi", "theta", "psi"), x[6:12], strict=True)),
        **dict(zip(("u", "v", "w", "p", "q", "r"), x[0:6], strict=True)),
        "est_x": own[0], "est_y": own[1], "est_z": own[2], "est_theta": own[4], "est_psi": own[5],
        "ms_x": ms_true[0], "ms_y": ms_true[1], "ms_z": ms_true[2], "ms_psi": ms_true[5],
        "est_ms_x": ms_est[0], "est_ms_y": ms_est[1], "est_ms_z": ms_est[2],
        "est_ms_psi": ms_est[5],
        "ref_x": ref_true[0], "ref_y": ref_true[1], "ref_z": ref_true[2], "ref_psi": ref_true[4],
        **dict(zip(("tau_u", "tau_v", "tau_w", "tau_q", "tau_r"), out.tau_end, strict=True)),
        **{f"T{i + 1}": thrust[i] for i in range(len(thrust))},
        "slack": float(np.max(out.slack)) if np.size(out.slack) else 0.0,
        "solve_ms": out.solve_ms, "solver_ok": out.ok,
        "constraint_violation": float(
            max(0.0, np.abs(commanded).max() - vehicle.thrusters.max_thrust_N)
        ),
        "depth_violation_m": float(max(0.0, x[8] - limit_true)),
        "rel_x_m": rel_true[0], "rel_y_m": rel_true[1], "rel_height_m": -rel_true[2],
        "optical_confidence": estimate.last_optical_confidence,
    }  # fmt: skip
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in row.items()}


def _plain(value):
    if hasattr(value, "value"):
        return value.value
    if isinstance(value, tuple):
        return [float(v) for v in value]
    if isinstance(value, np.floating):
        return float(value)
    return value
