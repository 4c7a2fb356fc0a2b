"""A closed-loop tracking run on the true state: the MPC follows the moving mother ship.

No sensors and no mission logic: the scenario's vehicle starts at the scenario's start
(`simulation.uuv_start`), under the mean of its current (`simulation.current`, without the
variation, so the run is deterministic), and tracks its mother ship's docking point
(`simulation.mothership_motion`) plus a fixed vertical offset (by default the mission's
`hover_offset_m`, the height the mission holds before the descent), in the `long` phase
until `switch_time_s`, then in `short`. Used to record the states the benchmark replays and
to test the controller end to end. The full docking mission (guidance, estimator, phased
descent) is `uuv_casadi.simulation.mission_loop`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uuv_casadi.controller.interface import Measurement, Reference
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import StepInputs
from uuv_casadi.formulation.solvers import PhaseSolver
from uuv_casadi.mission.geometry import depth_limit, docking_reference
from uuv_casadi.model.mothership_motion import MothershipTrajectory
from uuv_casadi.model.plant import PlantModel, build_plant
from uuv_casadi.model.thrusters import control_layout, thrust_allocation
from uuv_casadi.scenario import InitialPose, Scenario
from uuv_casadi.scenario.settings import VelocityFrame
from uuv_casadi.simulation.plant_integrator import PlantIntegrator


@dataclass
class TrackingRecord:
    """What a tracking run saw: per step the time, phase, step-function inputs and result."""

    times: list[float] = field(default_factory=list)
    phases: list[Phase] = field(default_factory=list)
    inputs: list[StepInputs] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)
    refs: list[np.ndarray] = field(default_factory=list)
    tau: list[np.ndarray] = field(default_factory=list)
    ok: list[bool] = field(default_factory=list)

    def phase_inputs(self, phase: Phase) -> list[StepInputs]:
        return [inp for inp, p in zip(self.inputs, self.phases, strict=True) if p == phase]


def horizon_reference(
    scenario: Scenario,
    motion: MothershipTrajectory,
    t: float,
    dt: float,
    horizon: int,
    psi_now: float,
    vertical_offset_m: float,
) -> Reference:
    """The true docking point + offset at t + dt .. t + Np dt (the vehicle's outputs); psi
    unwrapped near psi_now."""
    times = t + dt * np.arange(1, horizon + 1)
    ms = motion.poses(times)
    eta = docking_reference(ms, scenario.mothership, scenario.vehicle, vertical_offset_m)
    pose = eta[:, control_layout(scenario.vehicle).outputs_in_eta].T
    limit = depth_limit(ms, scenario.mothership, scenario.vehicle)
    return Reference.around(pose, limit, psi_now)


def initial_state(plant: PlantModel, start: InitialPose, current_ned: np.ndarray) -> np.ndarray:
    """The plant state at t = 0: `start`'s NED position [m], heading and body velocity
    [m/s] (relative to the water: the current [m/s, NED] added in the body frame), level,
    thrusters at rest."""
    layout = plant.layout
    x = np.zeros(plant.n_states)
    x[layout.position] = start.position_m
    psi = x[layout["psi"]] = math.radians(start.heading_deg)
    velocity = np.asarray(start.velocity_m_s, dtype=float)
    if start.velocity_frame is VelocityFrame.WATER:
        c, s = math.cos(psi), math.sin(psi)
        north, east, down = current_ned
        velocity = velocity + np.array([c * north + s * east, -s * north + c * east, down])
    x[layout.index(("u", "v", "w"))] = velocity
    return x


def tracking_run(
    scenario: Scenario,
    solvers: dict[Phase, PhaseSolver],
    duration_s: float = 240.0,
    switch_time_s: float = 120.0,
    vertical_offset_m: float | None = None,
) -> TrackingRecord:
    """Run the MPC on the true state of the scenario's vehicle from its start, under its
    mean current, after its mother ship, `vertical_offset_m` [m] above the docking point
    (default the mission's `hover_offset_m`); record every step."""
    sim = scenario.settings.simulation
    if vertical_offset_m is None:
        vertical_offset_m = scenario.settings.mission.hover_offset_m
    current_ned = sim.current.velocity_ned()
    motion = sim.mothership_motion.build(current_ned)
    vehicle = scenario.vehicle
    plant = build_plant(vehicle)
    layout = plant.layout
    integrator = PlantIntegrator(plant, sim.plant_step_s)
    pinv = thrust_allocation(vehicle)
    control = control_layout(vehicle)
    in_plant = layout.index(control.state.names)
    lag = vehicle.thrusters.lag if scenario.mpc.with_lag else None
    first = Phase.LONG if Phase.LONG in solvers else next(iter(solvers))
    controller = MpcController(solvers, lag, first)
    x = initial_state(plant, sim.uuv_start, current_ned)
    record = TrackingRecord()
    t = 0.0
    while t < duration_s - 1e-9:
        if t >= switch_time_s and Phase.SHORT in solvers:
            controller.set_phase(Phase.SHORT)
        measurement = Measurement(x[in_plant])
        spec = controller.next_spec
        psi = float(x[layout["psi"]])
        reference = horizon_reference(
            scenario, motion, t, spec.dt, spec.horizon, psi, vertical_offset_m
        )
        out = controller.step(measurement, reference)
        record.times.append(t)
        record.phases.append(out.phase)
        record.inputs.append(out.inputs)
        record.poses.append(x[layout.index(control.outputs.names)].copy())
        record.refs.append(reference.pose[:, 0].copy())
        record.tau.append(out.tau_end.copy())
        record.ok.append(out.ok)
        x = integrator.advance(x, pinv @ out.tau_start, pinv @ out.tau_end, current_ned, out.dt)
        t += out.dt
    return record
