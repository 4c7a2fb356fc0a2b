"""The scenario file (``configs/*.yaml``): vehicles, MPC, simulation, sensors, mission,
metric bands.

Paths inside a scenario are relative to the scenario file; a scenario may start from another
(``base:``, `layers`). Loaded and validated once; every
section but `vehicle`, `mothership` and `mpc` has defaults (docs/paper.md §8).
"""

from __future__ import annotations

import dataclasses
import enum
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uuv_casadi.codegen.budget import TargetBudget
from uuv_casadi.config import FieldError, from_mapping, require, require_range
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.controller.pid import PidConfig
from uuv_casadi.discretisation.hold import Hold, Method
from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.phase import (
    EXACT_SUBSTEPS_UNUSED,
    MpcConfig,
    Phase,
    PhaseSpec,
    QpSolver,
)
from uuv_casadi.formulation.solvers import Execution
from uuv_casadi.guidance.pose_filter import EstimatorConfig
from uuv_casadi.guidance.sensor_suite import SensorSettings
from uuv_casadi.migrations import ConfigDeprecationWarning
from uuv_casadi.mission.speeds import mission_speeds
from uuv_casadi.mission.state_machine import MetricBands, MissionConfig
from uuv_casadi.mission.thruster_health import FaultDetectionConfig
from uuv_casadi.model.authority import authority_findings
from uuv_casadi.model.current import CurrentConfig
from uuv_casadi.model.derived import max_generalised_force, plant_step_problem
from uuv_casadi.model.layout import ControlLayout
from uuv_casadi.model.mothership import MothershipParams, load_mothership
from uuv_casadi.model.mothership_motion import (
    MothershipMotionConfig,
    MotionKind,
    PrescribedMotion,
)
from uuv_casadi.model.params import Vec3, VehicleParams
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario.faults import FaultConfig, check_failure_sampling, check_faults
from uuv_casadi.scenario.layers import layered_scenario
from uuv_casadi.scenario.plant_truth import (
    PlantConfig,
    PlantTruth,
    check_plant_step,
    resolve_plant,
)
from uuv_casadi.scenario.plausibility import scenario_findings
from uuv_casadi.scenario.sampling import CampaignConfig


class VelocityFrame(str, enum.Enum):
    """What a start velocity is relative to: the ground, or the water (the current)."""

    GROUND = "ground"
    WATER = "water"


@dataclass(frozen=True)
class InitialPose:
    """Start pose: NED position [m] (depth positive down), heading [deg], and the body-frame
    velocity [u, v, w] [m/s] relative to `velocity_frame` (default: at rest over ground;
    "water" with zeros starts drifting with the current)."""

    position_m: Vec3 = (0.0, 0.0, 6.0)
    heading_deg: float = 0.0
    velocity_m_s: Vec3 = (0.0, 0.0, 0.0)
    velocity_frame: VelocityFrame = VelocityFrame.GROUND

    def __post_init__(self) -> None:
        for k, v in enumerate(self.velocity_m_s):
            require(abs(v) <= 10.0, "velocity_m_s", f"expected |component {k}| <= 10 m/s")


@dataclass(frozen=True)
class SimulationSettings:
    """Time, plant integration, start, current and mother-ship motion.

    plant_step_s: RK4 step of the plant (independent of the controller's).
    plant_execution: where the plant's RK4 runs, 'c' (generated C, from the build cache) or
    'casadi' (its virtual machine: the same numbers, about 3x slower); unset, where the
    MPCs' steps run (`controllers.qlpv_backend`).
    sensor_tick_s: sensors and estimator run on this grid; controller periods must be
    whole multiples of it.
    """

    duration_s: float = 1200.0
    plant_step_s: float = 0.02
    sensor_tick_s: float = 0.05
    seed: int = 0
    uuv_start: InitialPose = field(default_factory=InitialPose)
    current: CurrentConfig = field(default_factory=lambda: CurrentConfig(45.0, 0.5))
    mothership_motion: MothershipMotionConfig = field(
        default_factory=lambda: MothershipMotionConfig(
            kind=MotionKind.PRESCRIBED, prescribed=PrescribedMotion()
        )
    )
    plant_execution: Execution | None = None

    def __post_init__(self) -> None:
        require(
            self.duration_s > 0,
            "duration_s",
            f"expected a positive duration, got {self.duration_s}",
        )
        require(
            self.plant_step_s > 0,
            "plant_step_s",
            f"expected a positive step, got {self.plant_step_s}",
        )
        require(
            self.sensor_tick_s > 0,
            "sensor_tick_s",
            f"expected a positive tick, got {self.sensor_tick_s}",
        )
        require_range(self.duration_s, "duration_s", 1.0, 86400.0, " s")
        require_range(self.sensor_tick_s, "sensor_tick_s", 1e-3, 1.0, " s")
        require_range(self.plant_step_s, "plant_step_s", 1e-4, self.sensor_tick_s, " s")
        require(self.seed >= 0, "seed", f"expected a seed >= 0, got {self.seed}")


@dataclass(frozen=True)
class ControllerSettings:
    """Which controller `uuv-casadi run` uses by default, and the baselines' settings.

    default: the controller `uuv-casadi run` flies without --controller.
    qlpv_backend: where the MPCs' steps run: 'c' (generated C, compiled on demand) or
    'casadi' (CasADi's in-process virtual machine).
    mpc: the traditional MPC (fixed step, no lag, no restoring-term treatment).
    rpm_feedback: the MPC's lag states are the measured forces (thruster rpm feedback) rather
    than its open-loop lag model (beyond the paper; false = the paper).
    current_estimate: the MPCs' prediction models get the current measured by the DVL
    (bottom track minus water track: white noise current_noise_m_s per axis, low-passed with
    time constant current_filter_s); false = the paper's still-water prediction model.
    fault_detection: the thruster-health detector and re-allocation
    (`mission.thruster_health`).
    """

    default: ControllerKind = ControllerKind.QLPV_MPC
    qlpv_backend: Execution = Execution.C
    rpm_feedback: bool = True
    current_estimate: bool = True
    current_noise_m_s: float = 0.02
    current_filter_s: float = 20.0
    pid: PidConfig = field(default_factory=PidConfig)
    mpc: MpcConfig | None = None
    fault_detection: FaultDetectionConfig = field(default_factory=FaultDetectionConfig)

    def __post_init__(self) -> None:
        require(self.current_noise_m_s >= 0, "current_noise_m_s", "expected a noise >= 0")
        require(self.current_filter_s > 0, "current_filter_s", "expected a positive time")
        require_range(self.current_noise_m_s, "current_noise_m_s", 0.0, 10.0, " m/s")


@dataclass(frozen=True)
class ScenarioFile:
    """The scenario mapping, typed. `metrics` are the bands a run is scored with
    (`metrics.docking`); the docking tolerance the figures draw is `mission.success_xy_m`,
    the criterion the mission docks on."""

    vehicle: str
    mothership: str
    mpc: MpcConfig
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    sensors: SensorSettings = field(default_factory=SensorSettings)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    mission: MissionConfig = field(default_factory=MissionConfig)
    metrics: MetricBands = field(default_factory=MetricBands)
    controllers: ControllerSettings = field(default_factory=ControllerSettings)
    campaign: CampaignConfig | None = None
    plant: PlantConfig | None = None  # the truth the simulation flies (`plant_truth`)
    faults: tuple[FaultConfig, ...] = ()  # what goes wrong, and when (`scenario.faults`)
    title: str = ""  # one line naming the scenario in suite tables (default: the file's stem)
    target: TargetBudget = field(default_factory=TargetBudget)  # the step's budget (codegen)

    def __post_init__(self) -> None:
        require(
            len(self.title) <= 80 and not {"\n", "|"} & set(self.title),
            "title",
            "expected one line of at most 80 characters, without '|' (a table's separator)",
        )


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario: the file's settings plus the parameter files it names, and the
    warnings loading found (`model.authority`: a passive rotation with a small margin; the
    base's per-vehicle numbers a layer onto another vehicle replaced, `layers`)."""

    path: Path
    settings: ScenarioFile
    vehicle: VehicleParams
    mothership: MothershipParams
    vehicle_path: Path
    mothership_path: Path
    warnings: tuple[str, ...] = ()
    plant: PlantTruth | None = None  # None: the plant is the model (`plant_truth`)

    @property
    def mpc(self) -> MpcConfig:
        return self.settings.mpc


def with_qp_solver(scenario: Scenario, solver: QpSolver) -> Scenario:
    """The same scenario with every MPC phase using `solver`."""
    phases = {
        name: dataclasses.replace(spec, solver=solver) for name, spec in scenario.mpc.phases.items()
    }
    mpc = dataclasses.replace(scenario.mpc, phases=phases)
    return dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, mpc=mpc))


def _check_phases(source: str, key: str, mpc: MpcConfig, tick: float) -> None:
    for phase in Phase:
        if phase not in mpc.phases:
            raise ConfigError(
                source,
                f"{key}.phases",
                f"expected a '{phase.value}' phase (the mission flies every phase)",
            )
    for phase, spec in mpc.phases.items():
        ratio = spec.dt / tick
        if abs(ratio - round(ratio)) > 1e-9:
            raise ConfigError(
                source, f"{key}.phases.{phase.value}.dt",
                f"expected a whole multiple of simulation.sensor_tick_s = {tick} s, got {spec.dt}",
            )  # fmt: skip


def _check_outputs(
    source: str, key: str, mpc: MpcConfig, control: ControlLayout, vehicle: VehicleParams
) -> None:
    """Weights that fit the vehicle's controller (one per output and input; Bryson's rule
    needs authority in every input), and an attitude limit only on an attitude it predicts."""
    names = control.outputs.names
    authority = list(max_generalised_force(vehicle).values())
    for phase, spec in mpc.phases.items():
        where = f"{key}.phases.{phase.value}"
        try:
            spec.resolved_weights(control, authority)
        except FieldError as exc:
            raise ConfigError(source, f"{where}.weights.{exc.field}", str(exc)) from None
        for field_name, row in (("pitch_max_deg", "theta"), ("roll_max_deg", "phi")):
            if getattr(spec.constraints, field_name) is not None and row not in names:
                raise ConfigError(
                    source, f"{where}.constraints.{field_name}",
                    f"the vehicle's controller does not predict {row} ({control.describe()}); "
                    "remove the limit or predict the DOF",
                )  # fmt: skip


def _check_series(source: str, key: str, mpc: MpcConfig, vehicle: VehicleParams) -> None:
    """A truncated-series prediction (`discretisation: series`) that the thruster lag keeps
    stable: the series maps each lag pole lambda [1/s] to 1 + z (ZOH) or 1 + z + z^2 / 2
    (FOH), z = lambda dt, which must lie inside the unit circle, else the predicted lag
    diverges and every QP of the phase fails (a lag fast against dt: take `exact`)."""
    if not mpc.with_lag:
        return
    poles = np.concatenate([lag.poles for lag in vehicle.thrusters.lags])
    for phase, spec in mpc.phases.items():
        if spec.discretisation is not Method.SERIES:
            _check_exact(source, f"{key}.phases.{phase.value}", spec)
            continue
        z = poles * spec.dt
        gains = np.abs(1 + z + (z**2 / 2 if spec.hold is Hold.FOH else 0))
        worst = int(np.argmax(gains))
        if gains[worst] >= 1.0:
            raise ConfigError(
                source, f"{key}.phases.{phase.value}.discretisation",
                f"expected exact: the truncated series is unstable at dt = {spec.dt:g} s for "
                f"the thruster lag's pole {poles[worst]:.3g} 1/s (gain {gains[worst]:.3g} >= 1)",
            )  # fmt: skip


def _check_exact(source: str, where: str, spec: PhaseSpec) -> None:
    """`exact` (`discretisation.split_exponential`) is accurate and stable for any lag pole
    (the lag's exponential is computed, not integrated): nothing to refuse. A file that
    still states `exact_substeps` (the former RK4's, unused since 2026-12-25) gets one
    `ConfigDeprecationWarning` line."""
    if spec.exact_substeps != EXACT_SUBSTEPS_UNUSED:
        warnings.warn(
            f"{source}: {where}.exact_substeps: no longer used (the exact discretisation "
            "fixes its own squarings since 2026-12-25); remove the key",
            ConfigDeprecationWarning,
            stacklevel=2,
        )


def resolve_file(source: str, key: str, path: Path, named: str | None = None) -> Path:
    """An absolute path for a file the scenario names (a loop or a NUL byte is an error, as
    is a path where nothing exists: the scenario `source`, its `key` and the path as
    `named` there, or `path`; what is there is the loader's to judge)."""
    try:
        resolved = path.resolve()
        exists = os.path.lexists(resolved)
    except (OSError, RuntimeError, ValueError) as exc:
        raise ConfigError(source, key, f"cannot resolve the path ({exc})") from None
    if not exists:
        raise ConfigError(source, key, f"{named or path}: no such file")
    return resolved


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario YAML and the vehicle / mother-ship files it refers to."""
    path = Path(path)
    source = str(path)
    layered = layered_scenario(path)
    settings = from_mapping(ScenarioFile, layered.mapping, source)
    tick = settings.simulation.sensor_tick_s
    _check_phases(source, "mpc", settings.mpc, tick)
    if settings.controllers.mpc is not None:
        _check_phases(source, "controllers.mpc", settings.controllers.mpc, tick)
    pid_ratio = settings.controllers.pid.dt / tick
    if abs(pid_ratio - round(pid_ratio)) > 1e-9 or pid_ratio < 1 - 1e-9:
        raise ConfigError(source, "controllers.pid.dt", f"expected a whole multiple of {tick} s")
    sim = settings.simulation
    try:
        sim.mothership_motion.check_span(sim.duration_s, sim.sensor_tick_s)
    except FieldError as exc:
        key = f"simulation.mothership_motion.{exc.field}"
        raise ConfigError(source, key, f"{exc} (within simulation.duration_s)") from None
    vehicle_path = resolve_file(source, "vehicle", path.parent / settings.vehicle, settings.vehicle)
    mothership_path = resolve_file(
        source, "mothership", path.parent / settings.mothership, settings.mothership
    )
    vehicle = load_vehicle(vehicle_path)
    control = control_layout(vehicle)
    _check_outputs(source, "mpc", settings.mpc, control, vehicle)
    _check_series(source, "mpc", settings.mpc, vehicle)
    if settings.controllers.mpc is not None:
        _check_outputs(source, "controllers.mpc", settings.controllers.mpc, control, vehicle)
        _check_series(source, "controllers.mpc", settings.controllers.mpc, vehicle)
    speed = speed_through_water(settings)
    stiff = plant_step_problem(vehicle, sim.plant_step_s, speed)
    if stiff:
        raise ConfigError(source, "simulation.plant_step_s", f"{stiff} ({vehicle_path.name})")
    plant = resolve_plant(settings.plant, vehicle, source, path.parent)
    check_plant_step(plant, source, sim.plant_step_s, speed)
    check_faults(settings.faults, vehicle, source, sim.duration_s)
    failure = None if settings.campaign is None else settings.campaign.thruster_failure
    check_failure_sampling(failure, vehicle, source, sim.duration_s)
    water = speed - (settings.mission.approach_speed_m_s or 0.0)  # the current and station's
    errors, warnings = authority_findings(vehicle, mission_speeds(settings.mission, water, vehicle))
    if errors:
        raise ConfigError(str(vehicle_path), "controlled_dofs", errors[0])
    mothership = load_mothership(mothership_path)
    warnings += scenario_findings(
        source, settings.controllers.pid, sim, settings.sensors, vehicle, vehicle_path, mothership
    )
    return Scenario(
        path=path,
        settings=settings,
        vehicle=vehicle,
        mothership=mothership,
        vehicle_path=vehicle_path,
        mothership_path=mothership_path,
        warnings=(*layered.notes, *warnings),
        plant=plant,
    )


def speed_through_water(settings: ScenarioFile) -> float:
    """The steady speed through the water the docking asks of the vehicle [m/s]: the
    current (mean + 2 sigma of its variation) plus the mother ship's top ground speed over
    the run plus the approach speed of the reference governor (`model.authority`)."""
    sim = settings.simulation
    current = sim.current
    sigma = current.variation.sigma_m_s if current.variation is not None else 0.0
    times = np.arange(0.0, sim.duration_s + 1.0, 1.0)
    ship = sim.mothership_motion.build(current.velocity_ned()).velocities(times)
    ship_speed = float(np.max(np.linalg.norm(ship[:, :3], axis=1)))
    approach = settings.mission.approach_speed_m_s or 0.0
    return current.speed_m_s + 2 * sigma + ship_speed + approach
