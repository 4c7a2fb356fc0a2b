"""Thruster allocation, saturation, thrust-rpm map and the rpm transmission lag.

Allocation (PAPER.md §4): tau = B T with column i of B = [d_i; r_i x d_i] for a
thruster at r_i pointing along unit d_i (body frame). The controller commands the
five forces/moments [X, Y, Z, M, N] (roll is passive); T = B_c^+ tau_c is the
minimum-norm solution. For the shipped layout (coaxial main pair on the centre
line, vertical and lateral tunnel pairs on the centre line) it is the paper's
closed form with the pitch moment's sign flipped: the paper counts T4 L1 - T3 L2
as +tau_q, which in NED with vertical thrust positive *down* is -tau_q (pushing
the bow down pitches nose-down, theta < 0).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from uuv_casadi.model.layout import CONTROLLED_DOFS
from uuv_casadi.model.params import RpmLag, Thrusters


def allocation_matrix(thrusters: Thrusters) -> np.ndarray:
    """B (6 x n_thrusters): generalised force per newton of each thruster."""
    cols = []
    for unit in thrusters.units:
        r = np.asarray(unit.position_m, dtype=float)
        d = np.asarray(unit.direction, dtype=float)
        cols.append(np.concatenate([d, np.cross(r, d)]))
    return np.array(cols).T


def allocation_pinv(thrusters: Thrusters) -> np.ndarray:
    """B_c^+ (n_thrusters x 5): minimum-norm thrusts for commanded [X, Y, Z, M, N]."""
    return np.linalg.pinv(allocation_matrix(thrusters)[list(CONTROLLED_DOFS), :])


def saturate(thrust, max_thrust: float):
    """Per-thruster saturation |T_i| <= max_thrust [N]; a NaN command gives no thrust
    (fmax would turn it into full reverse)."""
    clipped = ca.fmin(ca.fmax(thrust, -max_thrust), max_thrust)
    return ca.if_else(ca.fabs(thrust) <= ca.inf, clipped, 0)


def rpm_to_thrust(thrusters: Thrusters, rpm):
    """T = K n|n| [N] (K from `Thrusters.thrust_coefficient`)."""
    return thrusters.thrust_coefficient * rpm * ca.fabs(rpm)


def thrust_to_rpm(thrusters: Thrusters, thrust):
    """Inverse of `rpm_to_thrust`: n = sign(T) sqrt(|T| / K) [rpm]."""
    return ca.sign(thrust) * ca.sqrt(ca.fabs(thrust) / thrusters.thrust_coefficient)


def lag_state_space(lag: RpmLag) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of G(s) = gain/(s^2 + a1 s + a0) with state [y, y_dot].

    Per thruster in the plant, y is the actual rpm and the input the commanded rpm.
    In the controller model the same block acts on each commanded generalised force:
    exact when the lag is linear in what it transmits (thrust proportional to rpm, or
    equal lags on all thrusters, since then B T commutes with G); with the quadratic
    thrust-rpm map it is a small-signal approximation whose DC thrust gain is
    dc_gain (the plant's is dc_gain^2).
    """
    a = np.array([[0.0, 1.0], [-lag.a0, -lag.a1]])
    b = np.array([[0.0], [lag.gain]])
    c = np.array([[1.0, 0.0]])
    return a, b, c
