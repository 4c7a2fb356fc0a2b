"""Euler-angle kinematics (Fossen 2011, eqs. 2.18, 2.28-2.29, 2.40).

All functions work on CasADi SX, MX or DM arguments and on plain floats.
eta = [x, y, z, phi, theta, psi] (NED position [m], zyx Euler angles [rad]),
nu = [u, v, w, p, q, r] (body-fixed velocities [m/s, rad/s]).
"""

from __future__ import annotations

import casadi as ca


def rotation_matrix(phi, theta, psi):
    """R_b^n(Theta): body-to-NED rotation for zyx Euler angles (Fossen eq. 2.18)."""
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    cth, sth = ca.cos(theta), ca.sin(theta)
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth),
        ca.horzcat(spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi),
        ca.horzcat(-sth, cth * sphi, cth * cphi),
    )


def euler_rate_matrix(phi, theta):
    """T_Theta: body angular velocity [p, q, r] to Euler-angle rates (Fossen eq. 2.29).

    Singular at theta = +-pi/2, which the pitch constraint keeps far away.
    """
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    cth, tth = ca.cos(theta), ca.tan(theta)
    return ca.vertcat(
        ca.horzcat(1, sphi * tth, cphi * tth),
        ca.horzcat(0, cphi, -sphi),
        ca.horzcat(0, sphi / cth, cphi / cth),
    )


def kinematics_matrix(eta):
    """J(eta) = blockdiag(R_b^n, T_Theta), so that eta_dot = J(eta) nu (Fossen eq. 2.40)."""
    phi, theta, psi = eta[3], eta[4], eta[5]
    return ca.diagcat(rotation_matrix(phi, theta, psi), euler_rate_matrix(phi, theta))


def skew(a):
    """S(a): the cross-product matrix, S(a) b = a x b."""
    return ca.vertcat(
        ca.horzcat(0, -a[2], a[1]),
        ca.horzcat(a[2], 0, -a[0]),
        ca.horzcat(-a[1], a[0], 0),
    )
