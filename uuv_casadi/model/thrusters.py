"""Thruster allocation, saturation, thrust-rpm map and the rpm transmission lag.

Allocation (docs/paper.md §4): tau = B T with column i of B = [d_i; r_i x d_i] for a
thruster at r_i pointing along unit d_i (body frame). The controller commands the
generalised forces of its controlled DOFs (`ControlLayout.controlled`); the thrusts
realise those rows *exactly* and, among the thrusts that do, the ones whose forces in the
passive rows are least in the least-squares sense, then the smallest:

    T = P tau_c,   P = (I - Z (B_p Z)^+ B_p) B_c^+,

with B_c / B_p the controlled / passive rows of B and Z a basis of the null space of
B_c. Exact in the commanded rows because a commanded force the vehicle asked for is not
traded against a passive moment (a least-squares fit over all six rows would do that,
by a ratio of units); the passive rows are then made as small as the null space allows,
so a sway command on a vehicle with its thrusters below the CG is not also a roll
command when other thrusters can cancel it. When the thrusters cannot act on a passive
row at all (the paper's vehicle, whose thrusters all lie on the centre line) B_p Z = 0
and P is the minimum-norm B_c^+, the paper's closed form with the pitch moment's sign
flipped: the paper counts T4 L1 - T3 L2 as +tau_q, which in NED with vertical thrust
positive *down* is -tau_q (pushing the bow down pitches nose-down, theta < 0).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from uuv_casadi.model.layout import ALWAYS_PREDICTED, DOF_NAMES, ControlLayout
from uuv_casadi.model.params import RpmLag, Thrusters, VehicleParams

#: Entries of B below this fraction of its largest are treated as zero (round-off of the
#: cross products), when deciding which rows the thrusters act on.
ACTUATION_TOLERANCE = 1e-9


def allocation_matrix(thrusters: Thrusters) -> np.ndarray:
    """B (6 x n_thrusters): generalised force per newton of each thruster."""
    cols = []
    for unit in thrusters.units:
        r = np.asarray(unit.position_m, dtype=float)
        d = np.asarray(unit.direction, dtype=float)
        cols.append(np.concatenate([d, np.cross(r, d)]))
    return np.array(cols).T


def actuated_dofs(thrusters: Thrusters) -> tuple[int, ...]:
    """The rows of B the thrusters act on at all."""
    b = np.abs(allocation_matrix(thrusters))
    return tuple(int(d) for d in np.flatnonzero(b.max(axis=1) > ACTUATION_TOLERANCE * b.max()))


def dependent_dofs(thrusters: Thrusters, dofs: tuple[int, ...]) -> tuple[int, ...]:
    """Those of `dofs` (in order) the thrusters cannot produce independently of the ones
    before them: empty when B restricted to `dofs` has full row rank."""
    b = allocation_matrix(thrusters)
    kept: list[int] = []
    dependent = []
    for dof in dofs:
        if np.linalg.matrix_rank(b[[*kept, dof], :]) > len(kept):
            kept.append(dof)
        else:
            dependent.append(dof)
    return tuple(dependent)


@lru_cache(maxsize=64)
def control_layout(params: VehicleParams) -> ControlLayout:
    """The vehicle's `ControlLayout`: its `controlled_dofs` (default: every DOF its
    thrusters act on) and `predicted_dofs`. Raises ValueError naming the DOFs the
    thrusters cannot command independently."""
    thr = params.thrusters
    if params.controlled_dofs is None:
        controlled = actuated_dofs(thr)
        stated = False
    else:
        layout = ControlLayout.from_names(params.controlled_dofs, ())
        controlled, stated = layout.controlled, True
    bad = dependent_dofs(thr, controlled)
    if bad:
        names = ", ".join(DOF_NAMES[d] for d in bad)
        rank = len(controlled) - len(bad)
        if stated:
            raise ValueError(
                f"the thrusters cannot produce {names} independently of the other controlled "
                f"DOFs (rank {rank} < {len(controlled)})"
            )
        raise ValueError(
            f"the thrusters cannot command {names} independently of the other DOFs they act "
            f"on (rank {rank} < {len(controlled)}): state controlled_dofs"
        )
    names = tuple(DOF_NAMES[d] for d in controlled)
    layout = ControlLayout.from_names(names, params.predicted_dofs)
    assert set(ALWAYS_PREDICTED) <= set(layout.predicted)
    return layout


def null_space(matrix: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the null space of `matrix` (columns), from its SVD."""
    _, sv, vt = np.linalg.svd(matrix)
    rank = int(np.sum(sv > max(matrix.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0)))
    return vt[rank:].T


def _pinv_above(matrix: np.ndarray, tolerance: float) -> np.ndarray:
    """The pseudo-inverse keeping singular values above an *absolute* `tolerance` (a
    coupling that is round-off of a zero must not be inverted)."""
    u, sv, vt = np.linalg.svd(matrix, full_matrices=False)
    keep = sv > tolerance
    return (vt[keep].T / sv[keep]) @ u[:, keep].T


def thrust_allocation(params: VehicleParams) -> np.ndarray:
    """P (n_thrusters x n_controlled): thrusts for the commanded generalised forces
    (module docstring)."""
    layout = control_layout(params)
    b = allocation_matrix(params.thrusters)
    b_c, b_p = b[list(layout.controlled), :], b[list(layout.passive), :]
    pinv = np.linalg.pinv(b_c)
    basis = null_space(b_c)
    coupling = b_p @ basis
    tolerance = ACTUATION_TOLERANCE * float(np.abs(b).max())
    if basis.size == 0 or np.abs(coupling).max(initial=0.0) <= tolerance:
        return pinv
    return pinv - basis @ _pinv_above(coupling, tolerance) @ (b_p @ pinv)


def passive_forces(params: VehicleParams) -> np.ndarray:
    """B_p P (n_passive x n_controlled): the passive rows' forces per commanded force."""
    layout = control_layout(params)
    b = allocation_matrix(params.thrusters)
    return b[list(layout.passive), :] @ thrust_allocation(params)


def saturate(thrust, lower, upper):
    """Per-thruster saturation lower_i <= T_i <= upper_i [N]; a NaN command gives no
    thrust (fmax would turn it into full reverse)."""
    clipped = ca.fmin(ca.fmax(thrust, lower), upper)
    return ca.if_else(ca.fabs(thrust) <= ca.inf, clipped, 0)


def _coefficient(thrusters: Thrusters, positive):
    """K per unit [N/rpm^2]: the forward one where `positive`, else the reverse one."""
    forward = ca.DM(thrusters.forward_coefficients)
    if thrusters.symmetric:
        return forward
    return ca.if_else(positive, forward, ca.DM(thrusters.reverse_coefficients))


def rpm_to_thrust(thrusters: Thrusters, rpm):
    """T = K_f n^2 (n >= 0) or -K_r n^2 (n < 0) [N] per unit (`Thrusters`)."""
    return _coefficient(thrusters, rpm >= 0) * rpm * ca.fabs(rpm)


def thrust_rate(thrusters: Thrusters, rpm, rpm_dot):
    """dT/dt = 2 K |n| n_dot [N/s] per unit."""
    return 2 * _coefficient(thrusters, rpm >= 0) * ca.fabs(rpm) * rpm_dot


def thrust_to_rpm(thrusters: Thrusters, thrust):
    """Inverse of `rpm_to_thrust`: n = sign(T) sqrt(|T| / K) [rpm]."""
    return ca.sign(thrust) * ca.sqrt(ca.fabs(thrust) / _coefficient(thrusters, thrust >= 0))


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
