"""6-DOF vehicle dynamics in Fossen's form, written once in *factored* form.

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau,   eta_dot = J(eta) nu,

with nu_r = nu - nu_c the velocity relative to an irrotational current that is
constant in NED (Fossen 2011, eq. 10.1 and Property 10.1; M = M_RB + M_A, CG at
the origin, C_RB parametrised independently of the linear velocity).

`factored_rhs(x, tau, p)` evaluates every state-dependent coefficient (C, D, J,
the current's body-frame components, the restoring factorisation) at a
*scheduling* state p, and is linear-affine in x. The nonlinear model is
f(x, tau) = factored_rhs(x, tau, p=x); the quasi-LPV matrices of
`uuv_casadi.scheduling` are its Jacobians in x and tau. The plant, the reduced
5-DOF controller model and the QLPV model therefore share one set of equations.

State x = [nu; eta] (`model.layout.RIGID_BODY`, nu first, as in the paper).
"""

from __future__ import annotations

from enum import Enum

import casadi as ca
import numpy as np

from uuv_casadi.model.kinematics import kinematics_matrix, rotation_matrix, skew
from uuv_casadi.model.layout import (
    CONTROLLED_DOFS,
    ETA_NAMES,
    NU_NAMES,
    REDUCED_STATES,
    RIGID_BODY,
)
from uuv_casadi.model.params import VehicleParams

_NU, _ETA = RIGID_BODY.span(NU_NAMES), RIGID_BODY.span(ETA_NAMES)


class Restoring(str, Enum):
    """How the restoring terms g(eta) are factored into A(p) x + a(p).

    SINC:  sin(a) = sinc(a_p) * a  into the angle's column, cos terms affine.
           Exact at p = x for every state, including u = 0.
    PAPER: the paper's function substitution, g(eta_p) * u / u_p into the surge
           column. Singular at u = 0, so u_p is guarded: |u_p| >= `PAPER_U_GUARD`.
           Exact at p = x only while |u| >= the guard.
    NONE:  restoring terms dropped (the "traditional" prediction model).
    """

    SINC = "sinc"
    PAPER = "paper"
    NONE = "none"


#: Guard on |u_p| for the paper's restoring substitution [m/s].
PAPER_U_GUARD = 0.05


def mass_matrix(params: VehicleParams) -> np.ndarray:
    """M = M_RB + M_A [kg, kg m^2], 6x6 (CG at the origin, principal axes)."""
    rb = params.rigid_body
    m = rb.mass_kg
    rigid = np.diag([m, m, m, *rb.inertia_kg_m2])
    return rigid - np.diag(params.added_mass.vector())


def coriolis_matrix(params: VehicleParams, nu):
    """C(nu) = C_RB(nu) + C_A(nu) (Fossen eqs. 3.57 and 6.43); skew-symmetric."""
    rb = params.rigid_body
    m = rb.mass_kg
    inertia = np.diag(rb.inertia_kg_m2)
    added = -params.added_mass.vector()  # positive added masses, diagonal M_A
    nu1, nu2 = nu[0:3], nu[3:6]
    a = ca.vertcat(added[0] * nu1[0], added[1] * nu1[1], added[2] * nu1[2])
    b = ca.vertcat(added[3] * nu2[0], added[4] * nu2[1], added[5] * nu2[2])
    c_rb = ca.diagcat(m * skew(nu2), -skew(ca.mtimes(inertia, nu2)))
    c_a = ca.vertcat(
        ca.horzcat(ca.DM.zeros(3, 3), -skew(a)),
        ca.horzcat(-skew(a), -skew(b)),
    )
    return c_rb + c_a


def damping_matrix(params: VehicleParams, nu):
    """D(nu) = -diag(linear) - diag(quadratic * |nu|) (positive-definite for nu != 0)."""
    lin = params.linear_damping.vector()
    quad = params.quadratic_damping.vector()
    return ca.diag(-lin - quad * ca.fabs(nu))


def sinc(a):
    """sin(a)/a, smooth through a = 0 (series below |a| < 1e-4, exact to rounding)."""
    return ca.if_else(ca.fabs(a) < 1e-4, 1 - a**2 / 6, ca.sin(a) / a)


def _restoring_factored(params: VehicleParams, eta, eta_p, nu, nu_p, variant: Restoring):
    """g(eta), CB above CG (Fossen eq. 4.6 with r_b = [0, 0, -GM]):
    g = [(W-B) s_th, -(W-B) c_th s_phi, -(W-B) c_th c_phi, B GM_T c_th s_phi, B GM_L s_th, 0],
    factored at the scheduling pose eta_p as `variant` says."""
    if variant is Restoring.NONE:
        return ca.DM.zeros(6, 1)
    hs = params.hydrostatics
    w_minus_b = -hs.net_buoyancy_N
    buoy = params.buoyancy_N
    phi_p, th_p = eta_p[3], eta_p[4]
    if variant is Restoring.PAPER:
        g_p = ca.vertcat(
            w_minus_b * ca.sin(th_p),
            -w_minus_b * ca.cos(th_p) * ca.sin(phi_p),
            -w_minus_b * ca.cos(th_p) * ca.cos(phi_p),
            buoy * hs.gm_transverse_m * ca.cos(th_p) * ca.sin(phi_p),
            buoy * hs.gm_longitudinal_m * ca.sin(th_p),
            0,
        )
        u_p = nu_p[0]
        sign = ca.if_else(u_p >= 0, 1, -1)
        u_guarded = sign * ca.fmax(ca.fabs(u_p), PAPER_U_GUARD)
        return g_p * (nu[0] / u_guarded)
    phi, th = eta[3], eta[4]
    return ca.vertcat(
        w_minus_b * sinc(th_p) * th,
        -w_minus_b * ca.cos(th_p) * sinc(phi_p) * phi,
        -w_minus_b * ca.cos(th_p) * ca.cos(phi_p),
        buoy * hs.gm_transverse_m * ca.cos(th_p) * sinc(phi_p) * phi,
        buoy * hs.gm_longitudinal_m * sinc(th_p) * th,
        0,
    )


def factored_rhs(
    params: VehicleParams, x, tau, p, current_ned=None, restoring: Restoring = Restoring.SINC
):
    """x_dot of the 6-DOF model with every coefficient scheduled at p (affine in x, tau).

    x, p: 12-vectors [nu; eta]; tau: 6-vector [N, N m] of generalised forces;
    current_ned: 3-vector current velocity in NED [m/s] (None = still water).
    """
    nu, eta = x[_NU], x[_ETA]
    nu_p, eta_p = p[_NU], p[_ETA]
    if current_ned is None:
        current_ned = ca.DM.zeros(3, 1)
    rot_p = rotation_matrix(eta_p[3], eta_p[4], eta_p[5])
    current_body = ca.mtimes(rot_p.T, current_ned)
    nu_c = ca.vertcat(current_body, ca.DM.zeros(3, 1))
    nu_r, nu_rp = nu - nu_c, nu_p - nu_c
    forces = (
        tau
        - ca.mtimes(coriolis_matrix(params, nu_rp), nu_r)
        - ca.mtimes(damping_matrix(params, nu_rp), nu_r)
        - _restoring_factored(params, eta, eta_p, nu, nu_p, restoring)
    )
    nu_r_dot = ca.solve(ca.DM(mass_matrix(params)), forces)
    nu_c_dot = ca.vertcat(ca.mtimes(skew(current_body), nu[3:6]), ca.DM.zeros(3, 1))
    eta_dot = ca.mtimes(kinematics_matrix(eta_p), nu)
    return ca.vertcat(nu_r_dot + nu_c_dot, eta_dot)


def vehicle_rhs(params: VehicleParams, x, tau, current_ned=None):
    """The nonlinear 6-DOF model f(x, tau, current): `factored_rhs` at p = x."""
    return factored_rhs(params, x, tau, x, current_ned, Restoring.SINC)


def _embed(values, positions: tuple[int, ...], size: int):
    """A `size`-vector holding values[i] at positions[i] and zeros elsewhere."""
    where = {int(k): i for i, k in enumerate(positions)}
    return ca.vertcat(*[values[where[k]] if k in where else 0 for k in range(size)])


def embed_reduced_state(x5):
    """CONTROLLER state [u, v, w, q, r, x, y, z, theta, psi] -> [nu; eta] with p = phi = 0."""
    return _embed(x5, REDUCED_STATES, RIGID_BODY.size)


def embed_reduced_forces(tau5):
    """[tau_u, tau_v, tau_w, tau_q, tau_r] -> 6-vector with K = 0."""
    return _embed(tau5, CONTROLLED_DOFS, 6)


def reduced_factored_rhs(
    params: VehicleParams, x5, tau5, p5, current_ned=None, restoring: Restoring = Restoring.SINC
):
    """The paper's roll-free 5-DOF model (PAPER.md §3): rows of the 6-DOF model at p = phi = 0."""
    full = factored_rhs(
        params,
        embed_reduced_state(x5),
        embed_reduced_forces(tau5),
        embed_reduced_state(p5),
        current_ned,
        restoring,
    )
    return full[list(REDUCED_STATES)]
