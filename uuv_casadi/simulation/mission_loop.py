"""The docking mission, end to end: the closed loop of plant, sensors, tracker, mission
logic and controller. Controllers act on estimates, never on the truth.

Per control period (the controller's own dt): the mission logic decides on the estimated
geometry (and the truth only for contact), the controller steps on the navigation estimate
and the reference built from the tracked mother ship, the row is logged, and the plant
advances in one CasADi call that returns its state on the sensor grid (`sensor_tick_s`),
where the sensors see the truth and the tracker fuses their fixes.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from uuv_casadi.buffered import BufferedCall
from uuv_casadi.controller.interface import (
    Command,
    Controller,
    ControllerKind,
    ControllerLost,
    Measurement,
)
from uuv_casadi.errors import one_line
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import Execution
from uuv_casadi.guidance.current_estimator import CurrentEstimator
from uuv_casadi.guidance.mothership_tracker import MothershipTracker
from uuv_casadi.guidance.sensor_suite import SensorStreams, SensorSuite
from uuv_casadi.mission.geometry import rod_tip_relative
from uuv_casadi.mission.observation import observe
from uuv_casadi.mission.reference import HorizonReference
from uuv_casadi.mission.state_machine import (
    TERMINAL_STAGES,
    FailureCause,
    MissionObservation,
    MissionStateMachine,
    Stage,
    blind_observation,
)
from uuv_casadi.model.current import CurrentProcess
from uuv_casadi.model.layout import NAVIGATION
from uuv_casadi.model.plant import build_plant
from uuv_casadi.model.thrusters import control_layout, thrust_allocation
from uuv_casadi.scenario import Scenario
from uuv_casadi.simulation.log import LOG_BLOCK, MissionResult, TimeseriesLog, plain
from uuv_casadi.simulation.plant_integrator import PlantIntegrator
from uuv_casadi.simulation.tracking import initial_state


class _DockingRun:
    """The state of one run: the world (plant, current, mother ship, sensors) and the
    vehicle's software (navigation, tracker, mission logic, reference, controller)."""

    def __init__(self, scenario: Scenario, controller: Controller, seed: int) -> None:
        cfg = scenario.settings
        sim = cfg.simulation
        self.scenario, self.controller = scenario, controller
        self.vehicle, self.mothership = scenario.vehicle, scenario.mothership
        seeds = np.random.SeedSequence(seed).spawn(5)  # one stream each, in this fixed order
        current_rng, usbl_rng, optical_rng, nav_rng, dvl_rng = map(np.random.default_rng, seeds)
        self.integrator = plant_integrator(scenario)
        self.plant = self.integrator.plant
        self.layout = self.plant.layout
        self.control_layout = control_layout(self.vehicle)
        self.pinv = thrust_allocation(self.vehicle)
        self._tracked = self.control_layout.outputs.index(("x", "y", "z", "psi"))
        self.current = CurrentProcess(sim.current, current_rng)
        self.current_ned = self.current.velocity()
        self.motion = sim.mothership_motion.build(sim.current.velocity_ned())
        self.sensors = SensorSuite(
            cfg.sensors,
            SensorStreams(usbl_rng, optical_rng, nav_rng),
            self.vehicle,
            self.mothership,
        )
        self.tracker = MothershipTracker(cfg.estimator)
        self.machine = MissionStateMachine(cfg.mission)
        self.reference = HorizonReference(self.vehicle, self.mothership, cfg.mission)
        ctrl = cfg.controllers
        self.current_estimator = (
            CurrentEstimator(
                self.current_ned, ctrl.current_noise_m_s, ctrl.current_filter_s, dvl_rng
            )
            if ctrl.current_estimate
            else None
        )
        self.rpm_feedback = ctrl.rpm_feedback
        self.x = initial_state(self.plant, sim.uuv_start, self.current_ned)
        self.t = 0.0
        self._to_navigation = self.layout.index(NAVIGATION.names)
        self.own = self.sensors.navigate(self.x[self._to_navigation])
        self.rod_tip_true = np.zeros(3)
        self.ms_predicted: np.ndarray | None = None  # the estimated ship at t + dt
        self.tracked: np.ndarray | None = None  # the controller's reference [x, y, z, psi]
        self.navigation_bad_since: float | None = None  # own navigation non-finite since [s]
        self.solver_fault_s = 0.0  # failed controller steps in a row [s]
        self.last_observation: MissionObservation | None = None
        self.ms_true = self.motion.pose(0.0)  # the true mother ship at t, set by `decide`
        self._ship_at = (0.0, self.ms_true)  # the last sensor tick's (t, ship pose)
        self._forces = BufferedCall(self.plant.forces)

    def _eta(self, x: np.ndarray) -> np.ndarray:
        return x[self.layout.eta]

    def decide(self) -> Stage:
        """The mission logic's step on the estimated geometry (contact from the truth).

        Without finite own navigation the last good observation stands in (its geometry is
        stale), carrying how long navigation has been bad, so the logic can fail on it."""
        t, machine = self.t, self.machine
        known_t, known_pose = self._ship_at
        ms_true = self.ms_true = known_pose if known_t == t else self.motion.pose(t)
        self.rod_tip_true = rod_tip_relative(
            self._eta(self.x), ms_true, self.mothership, self.vehicle
        )
        nav_ok = bool(np.isfinite(self.own).all())
        if nav_ok:
            self.navigation_bad_since = None
        elif self.navigation_bad_since is None:
            self.navigation_bad_since = t
        faults = {
            "navigation_fault_s": 0.0 if nav_ok else t - self.navigation_bad_since,
            "solver_fault_s": self.solver_fault_s,
        }
        faulty = any(v > 0 for v in faults.values())
        if self.tracker.initialised and nav_ok:
            obs = observe(
                t, self.own[NAVIGATION.eta], self.tracker, self.rod_tip_true, self.vehicle,
                self.mothership, self.scenario.settings.mission,
            )  # fmt: skip
            self.last_observation = obs
            return machine.update(t, dataclasses.replace(obs, **faults) if faulty else obs)
        if self.tracker.initialised and self.last_observation is not None:
            stale = dataclasses.replace(
                self.last_observation, time_since_fix_s=self.tracker.time_since_fix(t), **faults
            )
            return machine.update(t, stale)
        if faulty:
            return machine.update(t, dataclasses.replace(blind_observation(t), **faults))
        if t >= self.scenario.settings.mission.acquire_after_s:  # no fix yet: go and find one
            return machine.acquire(t)
        return machine.stage

    def control(self) -> Command:
        """The controller's step in the mission's phase, on the reference over its horizon."""
        self.controller.set_phase(self.machine.phase)
        reference, self.ms_predicted = self.reference.build(
            self.t, self.controller.next_spec, self.machine.setpoint,
            self.own[NAVIGATION.eta], self.tracker,
        )  # fmt: skip
        self.tracked = reference.pose[self._tracked, 0]
        lag = self._forces(x=self.x)["tau_and_rate"].copy() if self.rpm_feedback else None
        current = None if self.current_estimator is None else self.current_estimator.estimate
        measurement = Measurement.from_navigation(self.own, self.control_layout, lag, current)
        command = self.controller.step(measurement, reference)
        self.solver_fault_s = 0.0 if command.ok else self.solver_fault_s + command.dt
        return command

    def record(self, log: TimeseriesLog, command: Command) -> None:
        """Log this step's row (after `decide` and `control` at the same t)."""
        log.append(
            self.t, self.machine.stage, self.x, self.own, self.ms_true,
            self.ms_predicted, command,
            self.rod_tip_true, self.tracker.last_optical_confidence,
            self.machine.setpoint.vertical_offset_m or 0.0, self.reference.hold_depth,
            self.tracked,
        )  # fmt: skip

    def advance(self, command: Command) -> bool:
        """Fly the command for its period: the plant in one call, the sensors and the
        tracker on the sensor grid, then the current. False if the state diverged."""
        ticks = sensor_ticks(command.dt, self.scenario.settings.simulation.sensor_tick_s)
        states = self.integrator.advance_grid(
            self.x, self.pinv @ command.tau_start, self.pinv @ command.tau_end,
            self.current_ned, command.dt, ticks,
        )  # fmt: skip
        diverged = not np.isfinite(states).all()  # anywhere in the period: sense nothing
        if not diverged:
            times = self.t + (np.arange(ticks) + 1) * command.dt / ticks
            ships = self.motion.poses(times)  # the period's ship poses in one call
            truths = states[self._to_navigation].T
            self.own = self.sensors.period(times.tolist(), truths, ships, self.tracker)
            self._ship_at = (float(times[-1]), ships[-1])
        self.x = states[:, -1]
        self.t += command.dt
        if diverged:
            return False
        self.current_ned = self.current.step(command.dt)
        if self.current_estimator is not None:
            self.current_estimator.update(self.current_ned, command.dt)
        return True


def sensor_ticks(dt: float, tick_s: float) -> int:
    """Sensor ticks in a control period dt [s] (the plant's output grid for it)."""
    return max(1, round(dt / tick_s))


def plant_integrator(scenario: Scenario) -> PlantIntegrator:
    """The scenario's plant integrator (compiled when `simulation.plant_execution`, or
    else the MPCs' backend, is C)."""
    sim = scenario.settings.simulation
    where = sim.plant_execution or scenario.settings.controllers.qlpv_backend
    compiled, name = where is Execution.C, repr(scenario.vehicle)
    return PlantIntegrator(build_plant(scenario.vehicle), sim.plant_step_s, compiled, name)


def run_mission(
    scenario: Scenario,
    controller: Controller,
    kind: ControllerKind,
    seed: int | None = None,
    on_row: Callable[[dict], None] | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> MissionResult:
    """Fly one docking attempt. `on_row` receives each timeseries row, in blocks of
    `LOG_BLOCK` steps and at the end (also of a run that fails midway)."""
    sim = scenario.settings.simulation
    seed = sim.seed if seed is None else seed
    run = _DockingRun(scenario, controller, seed)
    log = TimeseriesLog(run.plant, scenario.vehicle, scenario.mothership)
    result = MissionResult(controller=ControllerKind(kind).value, seed=seed, log=log)
    started = time.perf_counter()
    try:
        while True:
            stage = run.decide()
            if stage in TERMINAL_STAGES or run.t >= sim.duration_s - 1e-9:
                break
            if result.phase_switch_time_s is None and run.machine.phase is Phase.SHORT:
                result.phase_switch_time_s = run.t
            command = run.control()
            run.record(log, command)
            if log.pending >= LOG_BLOCK:
                log.flush(on_row)
            if not run.advance(command):
                result.failure_cause = FailureCause.DIVERGED
                break
            if on_progress:
                on_progress(run.t)
    except KeyboardInterrupt:
        result.interrupted = True
    except ControllerLost as exc:  # an out-of-process controller died or hung
        result.failure_cause = FailureCause.CONTROLLER_LOST
        result.error = one_line(str(exc))
    except Exception as exc:  # a mid-run failure ends the run; its files are still written
        result.failure_cause = FailureCause.ERROR
        result.error = one_line(f"{type(exc).__name__}: {exc}")
    log.flush(on_row)
    return _outcome(result, run, started)


def _unexplained(interrupted: bool) -> FailureCause:
    return FailureCause.INTERRUPTED if interrupted else FailureCause.NOT_DOCKED


def _outcome(result: MissionResult, run: _DockingRun, started: float) -> MissionResult:
    machine = run.machine
    result.wall_time_s = time.perf_counter() - started
    result.events = [
        {"t": e.t, "kind": e.kind, **{k: plain(v) for k, v in e.detail.items()}}
        for e in machine.events
    ]
    result.success = machine.stage is Stage.DOCKED
    result.failure_cause = (
        machine.failure_cause
        or result.failure_cause
        or (None if result.success else _unexplained(result.interrupted))
    )
    result.docking_time_s = run.t if result.success else None
    result.solver_failures = run.controller.failures
    result.estimator = run.tracker.counts()
    return result
