"""Derived quantities of a vehicle parameter set (for ``uuv-casadi model show``), and the
plant step that resolves its fastest mode (checked by the scenario loader)."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from uuv_casadi.model.authority import passive_moments
from uuv_casadi.model.dynamics import mass_matrix, vehicle_rhs
from uuv_casadi.model.layout import FORCE_NAMES, NU_NAMES, RIGID_BODY
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import control_layout, thrust_allocation

#: The speed through the water at which `model show` states the passive moments [m/s]
#: (a scenario checks its own: `scenario.settings.speed_through_water`).
AUTHORITY_SPEED_M_S = 0.5
#: RK4 is stable for h lambda in the left half-disc of this radius (its stability region
#: reaches -2.785 on the real axis and +-2.83i on the imaginary one; |R(z)| <= 0.88 here).
RK4_RADIUS = 2.5


def fastest_mode(params: VehicleParams, speed_m_s: float) -> tuple[float, str]:
    """(|lambda| [1/s], which mode) of the plant's fastest linear mode: the 6-DOF model's
    Jacobian (damping, added mass, restoring) at rest and at `speed_m_s` through the water
    in surge, sway and heave (the quadratic damping's 2 |X_uu| U), or a thruster's rpm lag
    (the roots of s^2 + a1 s + a0)."""
    x = ca.SX.sym("x", 12)
    jac = ca.Function(
        "plant_jacobian", [x], [ca.jacobian(vehicle_rhs(params, x, ca.DM.zeros(6)), x)]
    )
    rate, mode = 0.0, "rigid body"
    for axis in (None, 0, 1, 2):
        state = np.zeros(12)
        if axis is not None:
            state[axis] = speed_m_s
        eig = np.abs(np.linalg.eigvals(np.array(jac(state)))).max()
        if eig > rate:
            rate = float(eig)
            mode = "damping and restoring" + (
                f" at {speed_m_s:.2g} m/s" if axis is not None else ""
            )
    for unit, lag in zip(params.thrusters.units, params.thrusters.lags, strict=True):
        pole = float(np.abs(np.roots([1.0, lag.a1, lag.a0])).max())
        if pole > rate:
            rate, mode = pole, f"thruster {unit.name}'s rpm lag"
    return rate, mode


def plant_step_problem(params: VehicleParams, plant_step_s: float, speed_m_s: float) -> str:
    """Why `plant_step_s` [s] cannot integrate this vehicle with RK4 ("" if it can):
    h |lambda| must stay within `RK4_RADIUS` for the fastest mode (`fastest_mode`), or
    every flight diverges."""
    rate, mode = fastest_mode(params, speed_m_s)
    if plant_step_s * rate <= RK4_RADIUS:
        return ""
    return (
        f"expected <= {RK4_RADIUS / rate:.3g} s: RK4 does not resolve the vehicle's {mode} "
        f"({rate:.3g} 1/s; h |lambda| <= {RK4_RADIUS:g})"
    )


def largest_force(column: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Largest s >= 0 with lower <= column * s <= upper and lower <= -column * s <= upper:
    the generalised force available in both directions when T = column * s."""
    reach = np.minimum(upper, -lower)  # either sign of the command meets either limit
    used = np.abs(column) > 0
    return float(np.min(reach[used] / np.abs(column[used]))) if used.any() else 0.0


def max_generalised_force(params: VehicleParams) -> dict[str, float]:
    """Largest |tau_j| [N, N m] per controlled DOF, others zero, through the allocation."""
    alloc = thrust_allocation(params)
    thr = params.thrusters
    return {
        FORCE_NAMES[dof]: largest_force(alloc[:, j], thr.lower_N, thr.upper_N)
        for j, dof in enumerate(control_layout(params).controlled)
    }


def steady_speed(linear: float, quadratic: float, force: float) -> float:
    """The steady speed under `force` (signed like it): the root s >= 0 of
    |quadratic| s^2 + |linear| s = |force|; inf without any damping."""
    lin, quad, push = abs(linear), abs(quadratic), abs(force)
    if quad == 0:
        speed = push / lin if lin > 0 else (math.inf if push > 0 else 0.0)
    else:
        speed = (-lin + math.sqrt(lin**2 + 4 * quad * push)) / (2 * quad)
    return math.copysign(speed, force)


def _bounded(speed: float) -> float | None:
    """A steady speed, or None where nothing damps it (strict JSON has no infinity)."""
    return speed if math.isfinite(speed) else None


def summary(params: VehicleParams) -> dict[str, Any]:
    """Parameters and derived quantities: mass diagonal, top speeds (None: undamped, no
    bound), restoring period, lag. Every value a finite number, a string or None, for any
    vehicle `load_vehicle` accepts (either form of M_A and D_L; the top speeds from D_L's
    diagonal and the quadratic derivatives)."""
    lin = -np.diag(params.linear_damping_matrix_array)  # X_u ... N_r, either form
    quad = params.quadratic_damping.vector()
    forces = max_generalised_force(params)
    speed_names = dict(zip(FORCE_NAMES, NU_NAMES, strict=True))
    max_speed = {
        speed_names[name]: _bounded(
            steady_speed(lin[FORCE_NAMES.index(name)], quad[FORCE_NAMES.index(name)], f)
        )
        for name, f in forces.items()
    }
    m = mass_matrix(params)
    pitch_stiffness = params.restoring_arms()[3]
    pitch_inertia = m[RIGID_BODY["q"], RIGID_BODY["q"]]
    heave = FORCE_NAMES.index("Z")
    lag = params.thrusters.lag
    wn, zeta = lag.natural_frequency_rad_s, lag.damping_ratio
    return {
        "name": params.name,
        "mass_matrix_diag": [float(v) for v in np.diag(m)],
        "weight_N": params.weight_N,
        "buoyancy_N": params.buoyancy_N,
        "max_generalised_force": forces,
        "max_speed": max_speed,
        "free_ascent_speed_m_s": _bounded(
            steady_speed(lin[heave], quad[heave], params.hydrostatics.net_buoyancy_N)
        ),
        "pitch_restoring_period_s": (
            2 * math.pi * math.sqrt(pitch_inertia / pitch_stiffness)
            if pitch_stiffness > 0
            else None
        ),
        "lag": {
            "natural_frequency_rad_s": wn,
            "damping_ratio": zeta,
            "dc_gain": lag.dc_gain,
            "settling_time_2pct_s": 4.0 / (zeta * wn),
        },
        "thrusters": [u.name for u in params.thrusters.units],
        "thrust_limits_N": {
            u.name: [float(lo), float(hi)]
            for u, lo, hi in zip(
                params.thrusters.units,
                params.thrusters.lower_N,
                params.thrusters.upper_N,
                strict=True,
            )
        },
        "control": control_layout(params).describe(),
        "passive": [p.describe(AUTHORITY_SPEED_M_S) for p in passive_moments(params)],
    }
