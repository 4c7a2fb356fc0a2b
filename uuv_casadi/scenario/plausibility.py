"""What a scenario asks of its vehicle and sensors, checked at load with the numbers.

Every command loads a scenario through `settings.load_scenario`, which calls
`scenario_findings` once the vehicle and the mother ship are read: each finding is an
error (a `ConfigError`: the run cannot succeed, so nothing flies) or a warning (it can,
but likely not as meant). The checks:

- the PID's per-DOF settings against the DOFs the vehicle commands
  (`PidConfig.check_for`), so the PID `run --controller pid` builds is the one `check`
  accepted;
- the current against the vehicle's top speed: holding station under the mother ship needs
  the speed through the water |v_ship(t) - v_current| (the largest over the run, the
  mother ship's motion as the scenario states it); beyond the largest horizontal steady
  speed at full thrust (surge or sway, what ``model show`` prints) no thrust can hold it:
  an error; beyond it only with the current's 2-sigma variation, a warning;
- the start against the guidance sensors: the USBL gives a fix only within
  ``sensors.usbl.max_range_m`` of the mother ship's transponder (the camera at a few
  metres), and the vehicle waits for one before it moves, so a start farther than both
  ranges from the transponder over the whole run never gets a fix: an error; beyond them
  at the start but within later (the mother ship comes closer), a warning;
- the vehicle file's own notes (`VehicleParams.notes`: a symmetrised M_A, a thruster
  outside the stated hull), as warnings.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uuv_casadi.config import FieldError
from uuv_casadi.controller.pid import PidConfig
from uuv_casadi.errors import ConfigError
from uuv_casadi.frames import body_point_earth
from uuv_casadi.guidance.sensor_suite import SensorSettings
from uuv_casadi.model.derived import max_generalised_force, steady_speed
from uuv_casadi.model.layout import FORCE_NAMES, NU_NAMES
from uuv_casadi.model.mothership import MothershipParams
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import control_layout

#: The grid [s] on which the mother ship's motion is sampled for the checks.
SAMPLE_S = 1.0
#: One knot [m/s], for messages in the unit the scenario states currents in.
KNOT_M_S = 1852.0 / 3600.0


def top_horizontal_speed(vehicle: VehicleParams) -> tuple[float, str] | None:
    """(speed [m/s], "u" or "v"): the largest steady speed at full thrust in surge or sway
    (`model.derived.steady_speed` of the largest generalised force through the allocation:
    ``model show``'s top speeds), or None when the vehicle commands neither."""
    forces = max_generalised_force(vehicle)
    linear = -np.diag(vehicle.linear_damping_matrix_array)
    quadratic = vehicle.quadratic_damping.vector()
    speeds = [
        (abs(steady_speed(linear[dof], quadratic[dof], forces[name])), NU_NAMES[dof])
        for dof, name in enumerate(FORCE_NAMES[:2])
        if name in forces
    ]
    return max(speeds) if speeds else None


def scenario_findings(
    source: str,
    pid: PidConfig,
    simulation,  # settings.SimulationSettings (not imported: settings imports this module)
    sensors: SensorSettings,
    vehicle: VehicleParams,
    vehicle_path: Path,
    mothership: MothershipParams,
) -> list[str]:
    """The warnings of the checks of the module docstring; raise `ConfigError` (naming
    `source`, the key and the numbers) for the first error."""
    try:
        pid.check_for(control_layout(vehicle))
    except FieldError as exc:
        raise ConfigError(source, f"controllers.pid.{exc.field}", str(exc)) from None
    times = np.arange(0.0, simulation.duration_s + SAMPLE_S, SAMPLE_S)
    current = simulation.current
    ship = simulation.mothership_motion.build(current.velocity_ned())
    warnings = [f"{vehicle_path}: {note}" for note in vehicle.notes]
    warnings += _current_findings(source, simulation, ship.velocities(times), vehicle)
    warnings += _range_findings(source, simulation, sensors, ship.poses(times), mothership)
    return warnings


def _current_findings(source: str, simulation, ship_velocity: np.ndarray, vehicle) -> list[str]:
    top = top_horizontal_speed(vehicle)
    if top is None:
        return []
    speed, dof = top
    current = simulation.current
    water = current.velocity_ned()[:2]
    need = float(np.max(np.linalg.norm(ship_velocity[:, :2] - water, axis=1)))
    sigma = current.variation.sigma_m_s if current.variation is not None else 0.0
    stated = f"{current.speed_m_s:.3g} m/s ({current.speed_m_s / KNOT_M_S:.3g} kn)"
    held = (
        f"holding station under the mother ship takes up to {need:.3g} m/s through the "
        f"water, {need / speed:.2g} x the vehicle's top speed at full thrust, {speed:.3g} m/s "
        f"({dof}, as `uuv-casadi model show` prints)"
    )
    if need > speed:
        raise ConfigError(
            source, "simulation.current", f"a current of {stated} cannot be held: {held}"
        )
    if need + 2 * sigma > speed:
        return [
            f"{source}: simulation.current: a current of {stated} with its variation "
            f"(2 sigma = {2 * sigma:.3g} m/s) may not be held: {held} without the variation"
        ]
    return []


def _range_findings(
    source: str, simulation, sensors: SensorSettings, poses: np.ndarray, mothership
) -> list[str]:
    reach = max(sensors.usbl.max_range_m, sensors.optical.max_range_m)
    start = np.asarray(simulation.uuv_start.position_m, dtype=float)
    offset = mothership.usbl_transponder_m
    transponder = np.stack([body_point_earth(pose, offset) for pose in poses])
    distance = np.linalg.norm(transponder - start, axis=1)
    if distance[0] <= reach:
        return []
    ranges = (
        f"sensors.usbl.max_range_m = {sensors.usbl.max_range_m:g} m (the camera's "
        f"{sensors.optical.max_range_m:g} m)"
    )
    closest = int(np.argmin(distance))
    if distance[closest] > reach:
        raise ConfigError(
            source, "simulation.uuv_start.position_m",
            f"the mother ship's transponder is {distance[0]:.4g} m from the start (at least "
            f"{distance[closest]:.4g} m over the run), beyond {ranges}: no fix would ever "
            "guide the vehicle",
        )  # fmt: skip
    first = int(np.argmax(distance <= reach))
    return [
        f"{source}: simulation.uuv_start.position_m: the mother ship's transponder is "
        f"{distance[0]:.4g} m from the start, beyond {ranges}; the vehicle waits for its "
        f"first fix until the mother ship comes within range (t = {first * SAMPLE_S:g} s)"
    ]
