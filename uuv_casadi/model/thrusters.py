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
    return allocation_of(allocation_matrix(params.thrusters), layout)


def allocation_of(b: np.ndarray, layout: ControlLayout) -> np.ndarray:
    """P (n_thrusters x n_controlled) of the module docstring for the allocation matrix
    `b` (6 x n_thrusters; a unit left out of it as a zero column gets a zero row, up to
    round-off: `mission.thruster_health` re-allocates over the units that remain so)."""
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


def _column(values):
    return values if isinstance(values, ca.SX) else ca.DM(values)


def _coefficient(thrusters: Thrusters, positive):
    """K per unit [N/rpm^2]: the forward one where `positive`, else the reverse one (the
    coefficients numbers, or SX symbols: `model.plant.parametric_plant`'s thrust map)."""
    forward = _column(thrusters.forward_coefficients)
    if thrusters.symmetric:
        return forward
    return ca.if_else(positive, forward, _column(thrusters.reverse_coefficients))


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
    """(A, B, C) of the lag G(s) with the two-state layout [y, y_dot] every lag channel has.

    Second order, G(s) = gain/(s^2 + a1 s + a0): y_dot is y's rate. First order,
    G(s) = gain/(tau s + 1): y' = (gain u - y)/tau and the second state is unused: no input
    drives it and y does not see it (A's second row and column are -1/tau on the diagonal
    only, a mode that decays from its initial 0 and stays there), so the transfer function
    from u to y is exactly first order; the layout (plant, controller state, C runtime, SIL
    frames, logs) keeps two states per channel whichever order the vehicle states.

    Per thruster in the plant, y is the actual rpm and the input the commanded rpm.
    In the controller model the same block acts on each commanded generalised force:
    exact when the lag is linear in what it transmits (thrust proportional to rpm, or
    equal lags on all thrusters, since then B T commutes with G); with the quadratic
    thrust-rpm map it is a small-signal approximation whose DC thrust gain is
    dc_gain (the plant's is dc_gain^2).
    """
    if lag.order == 1:
        rate = 1.0 / lag.time_constant_s
        a = np.array([[-rate, 0.0], [0.0, -rate]])
        b = np.array([[lag.gain * rate], [0.0]])
    else:
        a = np.array([[0.0, 1.0], [-lag.a0, -lag.a1]])
        b = np.array([[0.0], [lag.gain]])
    c = np.array([[1.0, 0.0]])
    return a, b, c


def lag_rhs(lag: RpmLag, y, y_dot, u) -> tuple:
    """(y', y_dot') of `lag_state_space` for inputs u (CasADi or NumPy, elementwise): the
    second-order form as y' = y_dot, y_dot' = -a0 y - a1 y_dot + gain u."""
    a, b, _ = lag_state_space(lag)
    if lag.order == 1:
        return a[0, 0] * y + b[0, 0] * u, a[1, 1] * y_dot
    return y_dot, a[1, 0] * y + a[1, 1] * y_dot + b[1, 0] * u


def lags_rhs(lags: tuple[RpmLag, ...], rpm, rpm_dot, rpm_cmd) -> tuple:
    """(rpm', rpm_dot') of every unit's lag (`lag_state_space`), elementwise: `lag_rhs`
    per unit, one vector expression when every lag is second order. The plant and the
    thruster-health prediction both use it, so that they state one lag."""
    if all(lag.order == 2 for lag in lags):
        mats = [lag_state_space(lag) for lag in lags]
        a10 = ca.DM([a[1, 0] for a, _, _ in mats])
        a11 = ca.DM([a[1, 1] for a, _, _ in mats])
        b10 = ca.DM([b[1, 0] for _, b, _ in mats])
        return rpm_dot, a10 * rpm + a11 * rpm_dot + b10 * rpm_cmd
    rows = [lag_rhs(lag, rpm[i], rpm_dot[i], rpm_cmd[i]) for i, lag in enumerate(lags)]
    return ca.vertcat(*(r[0] for r in rows)), ca.vertcat(*(r[1] for r in rows))


def lag_step_response(lag: RpmLag, t: np.ndarray) -> np.ndarray:
    """The lag's unit-step response y(t) divided by its final value dc_gain (analytic,
    from rest): 1 - exp(-t/tau) for a first-order lag; for a second-order one with poles
    p1, p2 of s^2 + a1 s + a0, 1 + (p2 e^(p1 t) - p1 e^(p2 t)) / (p1 - p2) (distinct real),
    1 - (1 + w t) e^(-w t) (double), or 1 - e^(-z w t) (cos(w_d t) + z / sqrt(1 - z^2)
    sin(w_d t)) with w_d = w sqrt(1 - z^2) (underdamped)."""
    t = np.asarray(t, dtype=float)
    if lag.order == 1:
        return -np.expm1(-t / lag.time_constant_s)
    wn, zeta = lag.natural_frequency_rad_s, lag.damping_ratio
    disc = lag.a1**2 - 4.0 * lag.a0
    if disc > 0:
        root = np.sqrt(disc)
        p1, p2 = (-lag.a1 + root) / 2.0, (-lag.a1 - root) / 2.0
        return 1.0 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2)
    if disc == 0:
        return 1.0 - (1.0 + wn * t) * np.exp(-wn * t)
    wd = wn * np.sqrt(1.0 - zeta**2)
    ratio = zeta / np.sqrt(1.0 - zeta**2)
    return 1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + ratio * np.sin(wd * t))
