"""The 4-DOF step test of the paper's Fig. 10/11: how well each prediction model variant
predicts the vehicle.

A step-test file is a scenario (``base:`` allowed; its `vehicle` is the one tested, its
short phase's `discretisation` the one the predictions use) with a ``step_test:`` section
(`StepTestConfig`); `load_step_test` reads it. A PID (controller/pid.py, gains from the
section, or derived from the vehicle) drives the full plant through steps in x, y, z and
psi from rest at `start_m`, every other commanded DOF held at zero. Every `stride` control
periods, each model variant predicts the next `horizon` steps from the measured state with
the commands the PID actually applied (its frozen QLPV discretisation, ZOH as the commands
were held, exactly as the MPC predicts, with the incremental residual of the previous
step), and the prediction is compared with the plant. Variants: traditional (no lag, no
restoring terms), lag only, the improved model (lag + restoring, sinc factorisation) and
the paper's divide-by-u restoring factorisation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uuv_casadi.config import FieldError, from_mapping, require, require_range
from uuv_casadi.controller.pid import PidConfig, PidController
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.condensing import discrete_model
from uuv_casadi.formulation.phase import Phase, PhaseSpec
from uuv_casadi.model.dynamics import Restoring
from uuv_casadi.model.layout import ETA
from uuv_casadi.model.params import Vec3, VehicleParams
from uuv_casadi.model.plant import build_plant
from uuv_casadi.model.thrusters import control_layout, thrust_allocation
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import ScenarioFile
from uuv_casadi.scenario.layers import scenario_mapping
from uuv_casadi.scenario.settings import resolve_file
from uuv_casadi.scheduling.qlpv import build_controller_model
from uuv_casadi.simulation.plant_integrator import PlantIntegrator

#: The axes the test steps and scores, and where they sit in the controller state and outputs.
STEPPED = ("x", "y", "z", "psi")

VARIANTS = {
    "traditional": (Restoring.NONE, False),
    "lag_only": (Restoring.NONE, True),
    "improved": (Restoring.SINC, True),
    "improved_paper_restoring": (Restoring.PAPER, True),
}


@dataclass(frozen=True)
class StepTestConfig:
    """The ``step_test:`` section: steps `step_m` [m] and `step_psi_deg` [deg] applied at
    t = 0 from rest at `start_m` (NED [m], level, heading 0), tracked for `duration_s` [s]
    by `pid` (a gain or `max_force` left out or stated as `vehicle` is derived from the
    vehicle, `PidConfig`) called every `dt` [s]; every `stride` periods each variant
    predicts `horizon` periods ahead."""

    start_m: Vec3
    step_m: Vec3
    step_psi_deg: float = 20.0
    duration_s: float = 120.0
    horizon: int = 60
    stride: int = 10
    dt: float = 0.1
    pid: PidConfig = field(default_factory=PidConfig)

    def __post_init__(self) -> None:
        require(self.duration_s > 0, "duration_s", "expected a positive duration")
        require_range(self.duration_s, "duration_s", 1.0, 3600.0, " s")
        require(1 <= self.horizon <= 1000, "horizon", "expected 1 <= horizon <= 1000")
        require(self.stride >= 1, "stride", "expected >= 1")
        require(self.dt > 0, "dt", "expected a positive step")
        require_range(self.dt, "dt", 1e-3, 10.0, " s")
        require(
            self.horizon * self.dt < self.duration_s,
            "horizon",
            "expected a prediction horizon (horizon * dt) shorter than duration_s",
        )
        require(
            abs(self.pid.dt - self.dt) <= 1e-9 * self.dt,
            "pid",
            f"expected pid.dt = dt = {self.dt} s (the PID is called every dt)",
        )


@dataclass(frozen=True)
class StepTest:
    """A loaded step-test file: the vehicle tested, the test, how its predictions are
    discretised (the scenario's short phase at the test's dt, ZOH: the commands are held)
    and the plant's RK4 step [s] (the scenario's `simulation.plant_step_s`)."""

    vehicle: VehicleParams
    config: StepTestConfig
    prediction: PhaseSpec
    plant_step_s: float


def load_step_test(path: str | Path) -> StepTest:
    """Read a step-test file: the scenario mapping (bases laid under it) without its
    ``step_test:`` section must be a valid scenario (`ScenarioFile`: an unknown key is a
    `ConfigError` as in any scenario) but for its `mothership`, which the step test does not
    fly and need not name; the section is `StepTestConfig`; the vehicle is the scenario's
    `vehicle` (relative to the file that names it). `uuv-casadi check` runs this on a file
    with a ``step_test:`` section."""
    path = Path(path)
    source = str(path)
    data = scenario_mapping(path)
    if "step_test" not in data:
        raise ConfigError(
            source, "step_test",
            "expected a step_test: section (steps, duration, PID; configs/step_test.yaml)",
        )  # fmt: skip
    section = data.pop("step_test")
    data.setdefault("mothership", "")  # the step test flies no mother ship: none is needed
    settings = from_mapping(ScenarioFile, data, source)
    config = from_mapping(StepTestConfig, section, source, "step_test")
    named = settings.vehicle
    vehicle = load_vehicle(resolve_file(source, "vehicle", path.parent / named, named))
    control = control_layout(vehicle)
    missing = [name for name in STEPPED if name not in control.outputs.names]
    if missing:
        raise ConfigError(
            source, "vehicle",
            f"the step test steps {', '.join(STEPPED)}; this vehicle's controller does not "
            f"predict {', '.join(missing)}",
        )  # fmt: skip
    try:
        config.pid.check_for(control)
    except FieldError as exc:
        raise ConfigError(source, f"step_test.pid.{exc.field}", str(exc)) from None
    short = settings.mpc.phases.get(Phase.SHORT)
    if short is None:
        raise ConfigError(source, "mpc.phases", "expected a 'short' phase (the step test "
                          "discretises its predictions as that phase does)")  # fmt: skip
    prediction = dataclasses.replace(short, dt=config.dt, hold=Hold.ZOH)
    return StepTest(vehicle, config, prediction, settings.simulation.plant_step_s)


def run_step_test(test: StepTest) -> dict:
    """Fly the step test; return per-variant RMS prediction errors and the recorded run."""
    vehicle, config = test.vehicle, test.config
    plant = build_plant(vehicle)
    integrator = PlantIntegrator(plant, test.plant_step_s)
    pinv = thrust_allocation(vehicle)
    control = control_layout(vehicle)
    pid = PidController(config.pid.for_vehicle(vehicle), control)
    layout = plant.layout
    x = np.zeros(plant.n_states)
    x[layout.position] = config.start_m
    eta_target = np.zeros(ETA.size)  # level
    eta_target[ETA.position] = np.add(config.start_m, config.step_m)
    eta_target[ETA["psi"]] = math.radians(config.step_psi_deg)
    target = eta_target[control.outputs_in_eta]
    steps = round(config.duration_s / config.dt)
    states, commands, forces = [x.copy()], [], []
    for _ in range(steps):
        tau = pid.step(x[layout.eta], target)
        forces.append(np.array(plant.forces(x)).ravel())
        x = integrator.advance(x, pinv @ tau, pinv @ tau, np.zeros(3), config.dt)
        states.append(x.copy())
        commands.append(tau)
    states, commands = np.array(states), np.array(commands)
    forces.append(np.array(plant.forces(x)).ravel())
    forces = np.array(forces)
    results = {}
    for name, (restoring, with_lag) in VARIANTS.items():
        model = build_controller_model(vehicle, restoring, with_lag)
        results[name] = _prediction_errors(
            model, test.prediction, with_lag, states, commands, forces, config
        )
    return {
        "variants": results,
        "horizon_s": config.horizon * config.dt,
        "final_pose_error": (
            states[-1][layout.index(STEPPED)] - eta_target[ETA.index(STEPPED)]
        ).tolist(),
        "times": (np.arange(steps + 1) * config.dt).tolist(),
        "poses": states[:, layout.index(STEPPED)].tolist(),
    }


def _prediction_errors(model, prediction, with_lag, states, commands, forces, config) -> dict:
    """RMS error [m, deg] of the stepped axes of `model`'s predictions, discretised as the
    MPC's `prediction` phase discretises (`formulation.condensing.discrete_model`)."""
    step_model = discrete_model(model, prediction)
    c = model.output_matrix
    in_plant = np.asarray(model.control.in_rigid_body)  # the plant's layout starts [nu; eta]
    stepped_in_outputs = model.control.outputs.index(STEPPED)
    stepped_in_state = model.control.state.index(STEPPED)
    n = len(commands)
    errors = []
    for k in range(1, n - config.horizon, config.stride):
        xk = _full(states[k][in_plant], forces[k], with_lag)
        xprev = _full(states[k - 1][in_plant], forces[k - 1], with_lag)
        a, b0, _ = (np.array(m) for m in step_model(xk, np.zeros(3)))
        residual = xk - a @ xprev - b0 @ commands[k - 1]
        pred = xk
        for j in range(config.horizon):
            pred = a @ pred + b0 @ commands[k + j] + residual
        truth = states[k + config.horizon][in_plant]
        errors.append((c @ pred)[stepped_in_outputs] - truth[stepped_in_state])
    err = np.array(errors)
    rms = np.sqrt(np.mean(err**2, axis=0))
    return {
        "rms_x_m": float(rms[0]),
        "rms_y_m": float(rms[1]),
        "rms_z_m": float(rms[2]),
        "rms_psi_deg": float(math.degrees(rms[3])),
        "predictions": len(err),
    }


def _full(state: np.ndarray, forces: np.ndarray, with_lag: bool) -> np.ndarray:
    return np.concatenate([state, forces]) if with_lag else state


def format_step_test(result: dict) -> str:
    """A Markdown table of the RMS prediction errors per model variant."""
    lines = [
        f"RMS error of {result['horizon_s']:.1f} s-ahead predictions during the 4-DOF step test",
        "",
        "| model variant | x [m] | y [m] | z [m] | psi [deg] |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, v in result["variants"].items():
        lines.append(
            f"| {name} | {v['rms_x_m']:.3f} | {v['rms_y_m']:.3f} | {v['rms_z_m']:.3f} "
            f"| {v['rms_psi_deg']:.2f} |"
        )
    return "\n".join(lines) + "\n"
