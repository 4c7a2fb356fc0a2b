"""The resolved scenario, for `uuv-casadi check`: every setting with the value a run uses and
where it came from: the file (no mark), a code default (`DEFAULT_MARK`, so a code default
never applies unseen) or the vehicle (`DERIVED_MARK`: a value that follows from the vehicle
file, `scenario.derived_settings`).

The code defaults are the paper scenario's (configs/paper_docking.yaml) except the keys of
`SCENARIO_SPECIFIC`: MPC tuning, the PID's limits and the current belong to a vehicle and a
sea, so the code's generic value differs; one left out is flagged (a test keeps the list
equal to the keys where the paper scenario and the code defaults disagree). The keys of
`PAPER_SCALED` are the paper scenario's but carry its vehicle's size; one left out of a
scenario whose vehicle is more than `SCALE_FACTOR` times lighter or heavier than the paper's
gets a note when the vehicle uses it (`scale_notes`).
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import os
from collections.abc import Iterator, Mapping
from pathlib import PurePosixPath
from typing import Any

from uuv_casadi import data_folder
from uuv_casadi.controller.pid import AXES
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario.examples import EXAMPLE_PACKAGES, shipped_config
from uuv_casadi.scenario.layers import scenario_mapping

DEFAULT_MARK = "  # default"
SPECIFIC_MARK = "  # default; scenario-specific: state it"
DERIVED_MARK = "  # from the vehicle"
#: The keys whose code default is generic, not the paper scenario's value.
SCENARIO_SPECIFIC = frozenset(
    [f"mpc.phases.{phase}.{key}" for phase in ("long", "short") for key in (
        "horizon", "slack_linear_weight", "constraint_stride", "disturbance_gain",
        "weights.kind")]
    + ["mpc.phases.short.constraints.heading_error_max_deg",
       "mpc.phases.short.constraints.cone_half_angle_deg",
       "simulation.current.direction_deg", "simulation.current.speed_kn",
       "controllers.pid.integral_limit", "controllers.pid.max_force"]
)  # fmt: skip
#: The keys whose default (the paper scenario's) carries the paper vehicle's scale: the
#: mission's lengths and speeds, the metric position band, the sensors' noises and fault
#: sizes [m, m/s], the MPC's acceptable errors [m], its slack weight (against the paper's
#: cost) and the close-range cone's apex offset [m], the PID's gains. Times, angles and
#: ratios are left out: they do not follow a vehicle's size the same way. A test keeps
#: every key an existing setting.
PAPER_SCALED = frozenset(
    [f"mission.{key}" for key in (
        "switch_xy_threshold_m", "hover_offset_m", "descent_band_m", "final_threshold_m",
        "align_tolerance_m", "ms_vertical_speed_deadband_m_s", "success_xy_m",
        "descent_rate_m_s", "press_offset_m", "press_hysteresis_m", "long_range_offset_m",
        "approach_speed_m_s", "band_hysteresis_m", "acquire_climb_rate_m_s",
        "acquire_min_depth_m")]
    + ["metrics.position_m"]
    + ["sensors.usbl.noise_base_m", "sensors.optical.noise_m",
       "sensors.optical.outlier_size_m", "sensors.navigation.position_noise_m",
       "sensors.navigation.depth_noise_m", "sensors.navigation.velocity_noise_m_s",
       "controllers.current_noise_m_s"]
    + [f"{mpc}.phases.{phase}.{key}"
       for mpc in ("mpc", "controllers.mpc") for phase in ("long", "short")
       for key in ("weights.bryson.acceptable_error.x_m", "weights.bryson.acceptable_error.y_m",
                   "weights.bryson.acceptable_error.z_m", "slack_weight")]
    + [f"{mpc}.phases.short.constraints.cone_apex_offset_m" for mpc in ("mpc", "controllers.mpc")]
    + [f"controllers.pid.{axis}" for axis in ("x", "y", "z", "phi", "theta", "psi")]
)  # fmt: skip
#: How many times lighter or heavier than the paper's vehicle a scenario's may be before a
#: left-out `PAPER_SCALED` key gets a note.
SCALE_FACTOR = 10.0
#: The scenario the code defaults are taken from, among the packaged example configs.
PAPER_SCENARIO = "paper_docking.yaml"


def plain(value: Any) -> str:
    """A resolved value as `check` prints it (YAML-like: enums by value, floats exactly)."""
    if isinstance(value, enum.Enum):
        return str(value.value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    if value is None:
        return "null"
    if dataclasses.is_dataclass(value):  # a list's entry (``faults:``): its stated keys
        items = ((f.name, getattr(value, f.name)) for f in dataclasses.fields(value))
        return "{" + ", ".join(f"{k}: {plain(v)}" for k, v in items if v is not None) + "}"
    return str(value)


def _mark(path: str, given: bool) -> str:
    if given:
        return ""
    return SPECIFIC_MARK if path in SCENARIO_SPECIFIC else DEFAULT_MARK


def resolved_lines(
    settings: Any,
    given: Any,
    path: str = "",
    indent: int = 0,
    derived: Mapping[str, str] | None = None,
) -> list[str]:
    """YAML-like lines of a loaded settings dataclass; `given` is the file's mapping at the
    same place (a key absent from it is marked as a default, as is all below it).

    `derived` maps a dotted key path to the text of the value it resolves to from the
    vehicle (`scenario.derived_settings.derived_values`): that key is printed with it, marked
    `DERIVED_MARK`, in place of the file's form (`max_force: vehicle`); a derived key that
    names no setting is printed at the end of its parent's block."""
    derived = derived or {}
    lines: list[str] = []
    pad = "  " * indent
    given = given if isinstance(given, dict) else {}
    names = set()
    for f in dataclasses.fields(settings):
        if not f.init:
            continue
        names.add(f.name)
        value, key = getattr(settings, f.name), f"{path}{f.name}"
        mark, sub = _mark(key, f.name in given), given.get(f.name)
        if key in derived:
            lines.append(f"{pad}{f.name}: {derived[key]}{DERIVED_MARK}")
        elif dataclasses.is_dataclass(value):
            lines.append(f"{pad}{f.name}:{mark}")
            lines += resolved_lines(value, sub, f"{key}.", indent + 1, derived)
        elif isinstance(value, dict) and any(dataclasses.is_dataclass(v) for v in value.values()):
            lines.append(f"{pad}{f.name}:{mark}")
            sub = sub if isinstance(sub, dict) else {}
            for item_key, item in value.items():
                name = plain(item_key)
                lines.append(f"{pad}  {name}:{_mark(f'{key}.{name}', name in sub)}")
                lines += resolved_lines(item, sub.get(name), f"{key}.{name}.", indent + 2, derived)
        else:
            lines.append(f"{pad}{f.name}: {plain(value)}{mark}")
            if mark == SPECIFIC_MARK:
                lines[-1] += f" ({key})"
    for key, text in derived.items():
        parent, _, name = key.rpartition(".")
        if (f"{parent}." if parent else "") == path and name not in names:
            lines.append(f"{pad}{name}: {text}{DERIVED_MARK}")
    return lines


def settings_items(settings: Any, given: Any, path: str = "") -> Iterator[tuple[str, Any, bool]]:
    """(dotted key, resolved value, whether the file states it) for every setting and
    section of `settings`, in the order `resolved_lines` prints them."""
    given = given if isinstance(given, dict) else {}
    for f in dataclasses.fields(settings):
        if not f.init:
            continue
        value, key, sub = getattr(settings, f.name), f"{path}{f.name}", given.get(f.name)
        yield key, value, f.name in given
        if dataclasses.is_dataclass(value):
            yield from settings_items(value, sub, f"{key}.")
        elif isinstance(value, dict) and any(dataclasses.is_dataclass(v) for v in value.values()):
            sub = sub if isinstance(sub, dict) else {}
            for item_key, item in value.items():
                name = plain(item_key)
                yield f"{key}.{name}", item, name in sub
                yield from settings_items(item, sub.get(name), f"{key}.{name}.")


@functools.lru_cache(maxsize=1)
def paper_vehicle() -> VehicleParams:
    """The vehicle the code defaults were tuned for: the one the packaged paper scenario
    (`PAPER_SCENARIO`) names, read from the packaged vehicle file."""
    named = scenario_mapping(shipped_config(PAPER_SCENARIO))["vehicle"]
    folder, *rest = PurePosixPath(os.path.normpath(PurePosixPath("configs") / named)).parts
    return load_vehicle(data_folder(EXAMPLE_PACKAGES[folder]).joinpath(*rest))


def paper_vehicle_mass_kg() -> float:
    """The mass of `paper_vehicle` [kg]."""
    return paper_vehicle().rigid_body.mass_kg


def flies_the_paper_vehicle(vehicle: VehicleParams) -> bool:
    """Whether `vehicle` is the paper's (its parameters, whatever the file's path): only
    then do the paper's reported figures belong beside a run's or a campaign's."""
    return vehicle == paper_vehicle()


def scale_notes(
    settings: Any,
    given: Any,
    mass_kg: float,
    paper_mass_kg: float,
    vehicle: VehicleParams | None = None,
) -> list[str]:
    """One line per `PAPER_SCALED` setting the file leaves to its default when the
    scenario's vehicle (`mass_kg`) is more than `SCALE_FACTOR` times lighter or heavier
    than the paper's (`paper_mass_kg`); none otherwise, nor for a default of null (off) or
    `vehicle` (derived from this vehicle), nor for a setting `vehicle` does not use (the
    PID gains of a DOF it does not command, the acceptable error of an output it does not
    predict: `unused_by`)."""
    ratio = max(mass_kg / paper_mass_kg, paper_mass_kg / mass_kg)
    if ratio <= SCALE_FACTOR:
        return []
    unused = unused_by(vehicle) if vehicle is not None else frozenset()
    than = f"{ratio:.0f}x {'lighter' if mass_kg < paper_mass_kg else 'heavier'}"
    return [
        f"{key} left to its default {plain(value)}, tuned for a vehicle of "
        f"{paper_mass_kg:g} kg (this one: {mass_kg:g} kg, {than})"
        for key, value, stated in settings_items(settings, given)
        if key in PAPER_SCALED - unused and not stated and value not in (None, "vehicle")
    ]


def unused_by(vehicle: VehicleParams) -> frozenset[str]:
    """The `PAPER_SCALED` keys `vehicle` never reads: the PID gains of the DOFs it does not
    command and the Bryson acceptable errors of the outputs it does not predict."""
    layout = control_layout(vehicle)
    commanded = {AXES[dof] for dof in layout.controlled}
    outputs = set(layout.outputs.names)
    unused: set[str] = set()
    for key in PAPER_SCALED:
        *_, block, name = key.split(".")
        if block == "pid" and name not in commanded:
            unused.add(key)
        if block == "acceptable_error" and name.rsplit("_", 1)[0] not in outputs:
            unused.add(key)
    return frozenset(unused)


def scenario_notes(settings: Any) -> list[str]:
    """What a valid scenario may still not mean to say: one line each."""
    notes = []
    duration, limit = settings.simulation.duration_s, settings.mission.t_max_s
    if duration < limit:
        notes.append(
            f"simulation.duration_s ({duration:g} s) is shorter than mission.t_max_s "
            f"({limit:g} s): a run that does not dock ends as not_docked, never as timeout"
        )
    return notes
