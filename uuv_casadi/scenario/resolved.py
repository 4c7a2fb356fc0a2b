"""The resolved scenario, for `uuv-casadi check`: every setting with the value a run uses,
marked where the file left it out (so a code default never applies unseen).

The code defaults are the paper scenario's (configs/paper_docking.yaml) except the keys of
`SCENARIO_SPECIFIC`: MPC tuning, the PID's limits and the current belong to a vehicle and a
sea, so the code's generic value differs; one left out is flagged (a test keeps the list
equal to the keys where the paper scenario and the code defaults disagree).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any

DEFAULT_MARK = "  # default"
SPECIFIC_MARK = "  # default; scenario-specific: state it"
#: The keys whose code default is generic, not the paper scenario's value.
SCENARIO_SPECIFIC = frozenset(
    [f"mpc.phases.{phase}.{key}" for phase in ("long", "short") for key in (
        "horizon", "slack_linear_weight", "constraint_stride", "disturbance_gain")]
    + ["mpc.phases.short.constraints.heading_error_max_deg",
       "mpc.phases.short.constraints.cone_half_angle_deg",
       "simulation.current.direction_deg", "simulation.current.speed_kn",
       "controllers.pid.integral_limit", "controllers.pid.max_force"]
)  # fmt: skip


def _plain(value: Any) -> str:
    if isinstance(value, enum.Enum):
        return str(value.value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_plain(v) for v in value) + "]"
    if value is None:
        return "null"
    return str(value)


def _mark(path: str, given: bool) -> str:
    if given:
        return ""
    return SPECIFIC_MARK if path in SCENARIO_SPECIFIC else DEFAULT_MARK


def resolved_lines(settings: Any, given: Any, path: str = "", indent: int = 0) -> list[str]:
    """YAML-like lines of a loaded settings dataclass; `given` is the file's mapping at the
    same place (a key absent from it is marked as a default, as is all below it)."""
    lines: list[str] = []
    pad = "  " * indent
    given = given if isinstance(given, dict) else {}
    for f in dataclasses.fields(settings):
        if not f.init:
            continue
        value, key = getattr(settings, f.name), f"{path}{f.name}"
        mark, sub = _mark(key, f.name in given), given.get(f.name)
        if dataclasses.is_dataclass(value):
            lines.append(f"{pad}{f.name}:{mark}")
            lines += resolved_lines(value, sub, f"{key}.", indent + 1)
        elif isinstance(value, dict) and any(dataclasses.is_dataclass(v) for v in value.values()):
            lines.append(f"{pad}{f.name}:{mark}")
            sub = sub if isinstance(sub, dict) else {}
            for item_key, item in value.items():
                name = _plain(item_key)
                lines.append(f"{pad}  {name}:{_mark(f'{key}.{name}', name in sub)}")
                lines += resolved_lines(item, sub.get(name), f"{key}.{name}.", indent + 2)
        else:
            lines.append(f"{pad}{f.name}: {_plain(value)}{mark}")
            if mark == SPECIFIC_MARK:
                lines[-1] += f" ({key})"
    return lines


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
