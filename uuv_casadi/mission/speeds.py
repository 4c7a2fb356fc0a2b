"""The speeds through the water a docking mission asks of its vehicle, each with what asks
it: the load-time authority check (`model.authority`) runs at every one.

The mission's reference moves at stated speeds on top of the water's and the station's
motion (`steady_m_s`: the current, mean + 2 sigma, plus the station's top ground speed):
the approach governor closes the initial gap at `approach_speed_m_s` (towards the fork
from behind it, forward, or from ahead of it, reversing: the moment bound holds for both),
ACQUIRE climbs at `acquire_climb_rate_m_s` and the descent sinks at `descent_rate_m_s`.
Those are flown steadily. A step of the reference is not governed: going back to
LONG_RANGE (optical lost, or ACQUIRE) puts the offset back up to `long_range_offset_m` at
once, and without a governor (`approach_speed_m_s: null`) the approach is a step too; the
controller may then fly the vehicle's top speed on that axis (`model show`'s).
"""

from __future__ import annotations

import math

from uuv_casadi.mission.state_machine import MissionConfig
from uuv_casadi.model.authority import MissionSpeed
from uuv_casadi.model.derived import max_generalised_force, steady_speed
from uuv_casadi.model.layout import FORCE_NAMES
from uuv_casadi.model.params import VehicleParams


def top_speeds(params: VehicleParams) -> dict[str, float]:
    """The steady top speed at full thrust per commanded force [m/s] ("X", "Y", "Z"; inf
    where nothing damps it), as `model show` prints them."""
    lin = params.linear_damping_matrix_array.diagonal()
    quad = params.quadratic_damping.vector()
    out = {}
    for name, force in max_generalised_force(params).items():
        if name in ("X", "Y", "Z"):
            dof = FORCE_NAMES.index(name)
            out[name] = abs(steady_speed(lin[dof], quad[dof], force))
    return out


def mission_speeds(
    mission: MissionConfig, steady_m_s: float, params: VehicleParams
) -> tuple[MissionSpeed, ...]:
    """Every speed through the water [m/s] the mission asks of `params` (module docstring);
    `steady_m_s` [m/s] is the water's and the station's share."""
    base = f"the current and the station's {steady_m_s:.2f} m/s"
    top = top_speeds(params)
    approach = mission.approach_speed_m_s
    speeds = []
    if approach is not None:
        speeds.append(
            MissionSpeed(
                steady_m_s + approach,
                f"approaching, forward or reversing: {base} + approach_speed_m_s {approach:g}",
            )
        )
    else:
        horizontal = max(top.get("X", 0.0), top.get("Y", 0.0))
        if math.isfinite(horizontal) and horizontal > 0:
            speeds.append(
                MissionSpeed(
                    steady_m_s + horizontal,
                    f"an approach step, approach_speed_m_s null, flown at up to the top "
                    f"speed {horizontal:.2f} m/s, forward or reversing, plus {base}",
                    steady=False,
                )
            )
    speeds += [
        MissionSpeed(
            steady_m_s + mission.acquire_climb_rate_m_s,
            f"climbing in ACQUIRE: {base} + acquire_climb_rate_m_s "
            f"{mission.acquire_climb_rate_m_s:g}",
        ),
        MissionSpeed(
            steady_m_s + mission.descent_rate_m_s,
            f"descending: {base} + descent_rate_m_s {mission.descent_rate_m_s:g}",
        ),
    ]
    heave = top.get("Z", 0.0)
    if math.isfinite(heave) and heave > 0:
        speeds.append(
            MissionSpeed(
                steady_m_s + heave,
                f"a step back up to long_range_offset_m, flown at up to the top heave "
                f"speed {heave:.2f} m/s, plus {base}",
                steady=False,
            )
        )
    return tuple(speeds)
