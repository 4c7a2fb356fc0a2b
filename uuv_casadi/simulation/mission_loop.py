"""The docking mission, end to end: the closed loop of plant, sensors, tracker, mission
logic and controller. Controllers act on estimates, never on the truth.

Per control period (the controller's own dt): the mission logic decides on the estimated
geometry (and the truth only for contact), the controller steps on the navigation estimate
and the reference built from the tracked mother ship, the row is logged, and the plant
advances in one CasADi call that returns its state on the sensor grid (`sensor_tick_s`),
where the sensors see the truth and the tracker fuses their fixes. A true roll or pitch
past the mission's attitude limit on that grid ends the run as `capsized` (`capsize`). A
scenario's ``faults:`` fire at the first control tick at or after their time (`faults`).
"""

from __future__ import annotations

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
from uuv_casadi.guidance.current_estimator import CurrentEstimator, CurrentSensor
from uuv_casadi.guidance.sensor_suite import SensorStreams, SensorSuite, SensorTick
from uuv_casadi.mission.geometry import rod_tip_relative
from uuv_casadi.mission.onboard import Onboard
from uuv_casadi.mission.state_machine import TERMINAL_STAGES, FailureCause, Stage
from uuv_casadi.mission.thruster_health import ThrusterHealth
from uuv_casadi.model.current import CurrentProcess
from uuv_casadi.model.layout import NAVIGATION
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.scenario import Scenario
from uuv_casadi.simulation.capsize import AttitudeWatch
from uuv_casadi.simulation.faults import FaultTimeline, fault_plant
from uuv_casadi.simulation.log import LOG_BLOCK, MissionResult, TimeseriesLog, plain
from uuv_casadi.simulation.observer import RunObserver
from uuv_casadi.simulation.plant_integrator import PlantIntegrator
from uuv_casadi.simulation.solver_faults import SolverFaults
from uuv_casadi.simulation.tracking import initial_state


def build_onboard(scenario: Scenario, initial_current: np.ndarray) -> Onboard:
    """The scenario's vehicle software (`Onboard`); the current estimate, when the scenario
    uses one, starts at `initial_current` [m/s, NED]."""
    cfg = scenario.settings
    ctrl = cfg.controllers
    current = (
        CurrentEstimator(initial_current, ctrl.current_filter_s) if ctrl.current_estimate else None
    )
    return Onboard(
        scenario.vehicle, scenario.mothership, cfg.mission, cfg.estimator,
        cfg.sensors.navigation.position_sigma_m(), current,
    )  # fmt: skip


class _DockingRun:
    """The state of one run: the world (plant, current, mother ship, sensors) and the
    vehicle's software (`Onboard`: navigation, tracker, mission logic, reference) and
    controller."""

    def __init__(
        self,
        scenario: Scenario,
        controller: Controller,
        seed: int,
        observer: RunObserver | None = None,
    ) -> None:
        cfg = scenario.settings
        sim = cfg.simulation
        self.scenario, self.controller, self.observer = scenario, controller, observer
        self.vehicle, self.mothership = scenario.vehicle, scenario.mothership
        seeds = np.random.SeedSequence(seed).spawn(5)  # one stream each, in this fixed order
        current_rng, usbl_rng, optical_rng, nav_rng, dvl_rng = map(np.random.default_rng, seeds)
        self.integrator = plant_integrator(scenario)
        self.plant = self.integrator.plant
        self.layout = self.plant.layout
        self.control_layout = control_layout(self.vehicle)
        self.health = ThrusterHealth(  # the allocation flown, and the units' health
            cfg.controllers.fault_detection, self.vehicle, self.layout, sim.plant_step_s
        )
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
        self.onboard = build_onboard(scenario, self.current_ned)
        self.dvl = CurrentSensor(cfg.controllers.current_noise_m_s, dvl_rng)
        self.machine = self.onboard.machine
        self.rpm_feedback = cfg.controllers.rpm_feedback
        self.x = initial_state(self.plant, sim.uuv_start, self.current_ned)
        self.t = 0.0
        self.faults = FaultTimeline.of(scenario, self.layout)  # None: no faults: section
        self.watch = AttitudeWatch(self.layout, cfg.mission.attitude_limit_deg)
        self.capsize = self.watch.first(np.zeros(1), self.x[:, None])  # set: the run ends
        self._to_navigation = self.layout.index(NAVIGATION.names)
        self.onboard.start(self.sensors.navigate(self.x[self._to_navigation]))
        if observer is not None:
            observer.started(self.onboard)
        self.rod_tip_true = np.zeros(3)
        self.ms_predicted: np.ndarray | None = None  # the estimated ship at t + dt
        self.tracked: np.ndarray | None = None  # the controller's reference [x, y, z, psi]
        self.solver_fault_s = 0.0  # failed controller steps in a row [s]
        self.solver_faults = SolverFaults()  # their runs, each with its status
        self.ms_true = self.motion.pose(0.0)  # the true mother ship at t, set by `decide`
        self._ship_at = (0.0, self.ms_true)  # the last sensor tick's (t, ship pose)
        self._forces = BufferedCall(self.plant.forces)

    @property
    def own(self) -> np.ndarray:
        """Own navigation [eta; nu], the latest."""
        return self.onboard.own

    def _eta(self, x: np.ndarray) -> np.ndarray:
        return x[self.layout.eta]

    def _sense(self, ticks: list[SensorTick]) -> None:
        for tick in ticks:
            used = self.onboard.sense(tick)
            if self.observer is not None:
                self.observer.sensed(tick, used, self.onboard)

    def decide(self) -> Stage:
        """The mission logic's step (`Onboard.decide`), contact from the truth."""
        t = self.t
        known_t, known_pose = self._ship_at
        ms_true = self.ms_true = known_pose if known_t == t else self.motion.pose(t)
        self.rod_tip_true = rod_tip_relative(
            self._eta(self.x), ms_true, self.mothership, self.vehicle
        )
        stage = self.onboard.decide(t, self.rod_tip_true, self.solver_fault_s)
        if self.observer is not None:
            self.observer.decided(t, self.rod_tip_true, self.onboard)
        return stage

    def control(self) -> Command:
        """The controller's step in the mission's phase, on the reference over its horizon."""
        self.controller.set_phase(self.machine.phase)
        reference, self.ms_predicted = self.onboard.plan(self.t, self.controller.next_spec)
        self.tracked = reference.pose[self._tracked, 0]
        lag = self._forces(x=self.x)["tau_and_rate"].copy() if self.rpm_feedback else None
        current = None if self.onboard.current is None else self.onboard.current.estimate
        measurement = Measurement.from_navigation(self.own, self.control_layout, lag, current)
        command = self.controller.step(measurement, reference)
        self.solver_fault_s = 0.0 if command.ok else self.solver_fault_s + command.dt
        self.solver_faults.record(self.t, command)
        if self.observer is not None:
            self.observer.stepped(self.t, measurement, command, reference, self.onboard)
        return command

    def record(self, log: TimeseriesLog, command: Command) -> None:
        """Log this step's row (after `decide` and `control` at the same t)."""
        log.append(
            self.t, self.machine.stage, self.x, self.own, self.ms_true,
            self.ms_predicted, command,
            self.rod_tip_true, self.onboard.tracker.last_optical_confidence,
            self.machine.setpoint.vertical_offset_m or 0.0, self.onboard.reference.hold_depth,
            self.tracked,
        )  # fmt: skip

    def advance(self, command: Command) -> bool:
        """Fly the command for its period: the plant in one call, the sensors and the
        tracker on the sensor grid, then the current. False if the state diverged."""
        ticks = sensor_ticks(command.dt, self.scenario.settings.simulation.sensor_tick_s)
        start, end = self.health.commands(self.t, self.x, command, self.controller, self.machine)
        faults = None
        if self.faults is not None:  # what the units receive, and the plant's fault input
            (start, end), faults = self.faults.commands(start, end), self.faults.parameters()
        states = self.integrator.advance_grid(
            self.x, start, end, self.current_ned, command.dt, ticks, faults
        )
        diverged = not np.isfinite(states).all()  # anywhere in the period: sense nothing
        if not diverged:
            times = self.t + (np.arange(ticks) + 1) * command.dt / ticks
            ships = self.motion.poses(times)  # the period's ship poses in one call
            truths = states[self._to_navigation].T
            sensed = self.sensors.period(times.tolist(), truths, ships)
            self._sense(sensed if self.faults is None else self.faults.sensed(sensed))
            self._ship_at = (float(times[-1]), ships[-1])
            self.capsize = self.watch.first(times, states)
        self.x = states[:, -1]
        self.t += command.dt
        if diverged:
            return False
        self.current_ned = self.current.step(command.dt)
        if self.onboard.current is not None:
            measured = self.dvl.measure(self.current_ned)
            measured = measured if self.faults is None else self.faults.current(measured)
            self.onboard.measure_current(measured, command.dt)
            if self.observer is not None:
                self.observer.current_measured(self.t, measured)
        return True


def sensor_ticks(dt: float, tick_s: float) -> int:
    """Sensor ticks in a control period dt [s] (the plant's output grid for it)."""
    return max(1, round(dt / tick_s))


def plant_integrator(scenario: Scenario) -> PlantIntegrator:
    """The scenario's plant integrator (compiled when `simulation.plant_execution`, or
    else the MPCs' backend, is C)."""
    sim = scenario.settings.simulation
    where = sim.plant_execution or scenario.settings.controllers.qlpv_backend
    plant, name = fault_plant(scenario)  # the model's own plant without plant: or faults:
    return PlantIntegrator(plant, sim.plant_step_s, where is Execution.C, name)


def run_mission(
    scenario: Scenario,
    controller: Controller,
    kind: ControllerKind,
    seed: int | None = None,
    on_row: Callable[[dict], None] | None = None,
    on_progress: Callable[[float], None] | None = None,
    observer: RunObserver | None = None,
) -> MissionResult:
    """Fly one docking attempt. `on_row` receives each timeseries row, in blocks of
    `LOG_BLOCK` steps and at the end (also of a run that fails midway); `observer` sees the
    sensors, the current measurements and each control step as they happen."""
    sim = scenario.settings.simulation
    seed = sim.seed if seed is None else seed
    run = _DockingRun(scenario, controller, seed, observer)
    on_block = None if observer is None else observer.finished
    log = TimeseriesLog(run.plant, scenario.vehicle, scenario.mothership)
    result = MissionResult(controller=ControllerKind(kind).value, seed=seed, log=log)
    started = time.perf_counter()
    try:
        while run.capsize is None:
            stage = run.decide()
            if stage in TERMINAL_STAGES or run.t >= sim.duration_s - 1e-9:
                break
            if result.phase_switch_time_s is None and run.machine.phase is Phase.SHORT:
                result.phase_switch_time_s = run.t
            if run.faults is not None and run.faults.due(run.t, result.phase_switch_time_s):
                log.flush(on_row, on_block)  # rows before keep theirs
                run.x = run.faults.fire(run.t, run.x, result.phase_switch_time_s)
                log.plant = run.faults.logged(run.plant)
            command = run.control()
            run.record(log, command)
            if log.pending >= LOG_BLOCK:
                log.flush(on_row, on_block)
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
    log.flush(on_row, on_block)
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
    if result.failure_cause is FailureCause.CONTROLLER_LOST:  # the loop's cause, said once
        result.events.append({"t": run.t, "kind": "controller_lost", "cause": result.error})
    if run.capsize is not None:
        result.failure_cause = FailureCause.CAPSIZED
        result.events.append(run.capsize.event())
    if run.faults is not None:
        result.events = run.faults.merged(result.events)
    result.events = run.solver_faults.merged(result.events)
    result.success = machine.stage is Stage.DOCKED
    result.failure_cause = (
        machine.failure_cause
        or result.failure_cause
        or (None if result.success else _unexplained(result.interrupted))
    )
    result.docking_time_s = run.t if result.success else None
    result.solver_failures = run.controller.failures
    result.estimator = run.onboard.tracker.counts()
    return result
