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
from uuv_casadi.model.params import RpmLag, VehicleParams
from uuv_casadi.model.thrusters import control_layout, lag_step_response, thrust_allocation

#: The speed through the water at which `model show` states the passive moments [m/s]
#: (a scenario checks its own: `scenario.settings.speed_through_water`).
AUTHORITY_SPEED_M_S = 0.5
#: RK4 is stable for h lambda in the left half-disc of this radius (its stability region
#: reaches -2.785 on the real axis and +-2.83i on the imaginary one; |R(z)| <= 0.88 here).
RK4_RADIUS = 2.5
#: `model show`'s settling band: the lag's step response within 2 % of its final value.
SETTLING_BAND = 0.02


def fastest_mode(params: VehicleParams, speed_m_s: float) -> tuple[float, str]:
    """(|lambda| [1/s], which mode) of the plant's fastest linear mode: the 6-DOF model's
    Jacobian (damping, added mass, restoring) at rest and at `speed_m_s` through the water
    in surge, sway and heave (the quadratic damping's 2 |X_uu| U), or a thruster's rpm lag
    (the roots of s^2 + a1 s + a0, or 1/tau)."""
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
        pole = float(np.abs(lag.poles).max())
        if pole > rate:
            rate, mode = pole, f"thruster {unit.name}'s rpm lag"
    return rate, mode


def settling_time(lag: RpmLag, band: float) -> float:
    """The last time [s] the lag's step response from rest is `band` (a fraction) or more
    away from its final value: the root of |e(t)| = band, e = 1 - `lag_step_response`.

    A first-order lag settles at tau ln(1/band); an overdamped or critically damped pair
    approaches monotonically (one root, bracketed by doubling); an underdamped one has its
    extrema at t_k = k pi / w_d with |e(t_k)| = exp(-z w t_k) and is monotonic between
    them, so the root lies between the last extremum beyond the band and the next. Not
    4 / (z w), the envelope's figure, which is 3x short for an overdamped pair."""
    if not 0 < band < 1:
        raise ValueError(f"band must be in (0, 1), got {band}")
    if lag.order == 1:
        return lag.time_constant_s * math.log(1.0 / band)

    def excess(t: float) -> float:
        return abs(1.0 - float(lag_step_response(lag, np.array(t)))) - band

    zeta, wn = lag.damping_ratio, lag.natural_frequency_rad_s
    if zeta < 1:
        sigma, wd = zeta * wn, wn * math.sqrt(1.0 - zeta**2)
        half = math.pi / wd
        last = math.floor(math.log(1.0 / band) / (sigma * half))  # |e(t_k)| > band for k <= last
        if math.exp(-sigma * last * half) <= band:
            last -= 1
        lo, hi = last * half, (last + 1) * half
    else:
        lo, hi = 0.0, 1.0 / wn
        while excess(hi) > 0:
            lo, hi = hi, 2.0 * hi
    for _ in range(200):  # bisection: excess(lo) > 0 >= excess(hi)
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if excess(mid) > 0 else (lo, mid)
    return hi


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
    bound), restoring period, the shared lag (its order; tau [s] or None, omega_n [rad/s]
    (1/tau for a first-order lag), zeta or None, DC gain and `settling_time`). Every value
    a finite number, a string or None, for any vehicle `load_vehicle` accepts (either form
    of M_A and D_L; the top speeds from D_L's diagonal and the quadratic derivatives)."""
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
            "order": lag.order,
            "time_constant_s": lag.time_constant_s,
            "natural_frequency_rad_s": lag.natural_frequency_rad_s,
            "damping_ratio": lag.damping_ratio,
            "dc_gain": lag.dc_gain,
            "settling_time_2pct_s": settling_time(lag, SETTLING_BAND),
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
