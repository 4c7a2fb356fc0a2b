"""6-DOF vehicle dynamics in Fossen's form, written once in *factored* form.

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau,   eta_dot = J(eta) nu,

with nu_r = nu - nu_c the velocity relative to an irrotational current that is
constant in NED (Fossen 2011, eq. 10.1 and Property 10.1): M = M_RB + M_A with the CG at
r_g (eq. 3.44), C_RB parametrised independently of the linear velocity (eq. 3.60),
C_A of a general symmetric M_A (eq. 6.43), D = D_L + diag(quadratic |nu_r|), and the
restoring g(eta) of eq. 4.6 for any CG and CB.

`factored_rhs(x, tau, p)` evaluates every state-dependent coefficient (C, D, J,
the current's body-frame components, the restoring factorisation) at a
*scheduling* state p, and is linear-affine in x. The nonlinear model is
f(x, tau) = factored_rhs(x, tau, p=x); the quasi-LPV matrices of
`uuv_casadi.scheduling` are its Jacobians in x and tau. The plant, the controller's
reduced model (`reduced_factored_rhs`: the rows of the DOFs it predicts) and the QLPV
model therefore share one set of equations.

State x = [nu; eta] (`model.layout.RIGID_BODY`, nu first, as in the paper).
"""

from __future__ import annotations

from enum import Enum

import casadi as ca
import numpy as np

from uuv_casadi.model.kinematics import kinematics_matrix, rotation_matrix, skew
from uuv_casadi.model.layout import ETA_NAMES, NU_NAMES, RIGID_BODY, ControlLayout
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


def _skew_np(a) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def inertia_about_origin(params: VehicleParams) -> np.ndarray:
    """I_o = I_g - m S(r_g)^2 [kg m^2] (Fossen eq. 3.35, parallel axes)."""
    rb = params.rigid_body
    s_g = _skew_np(rb.cg_m)
    return rb.inertia_matrix() - rb.mass_kg * (s_g @ s_g)


def rigid_body_mass_matrix(params: VehicleParams) -> np.ndarray:
    """M_RB = [[m I, -m S(r_g)], [m S(r_g), I_o]] [kg, kg m, kg m^2] (Fossen eq. 3.44)."""
    m = params.rigid_body.mass_kg
    s_g = m * _skew_np(params.rigid_body.cg_m)
    return np.block([[m * np.eye(3), -s_g], [s_g, inertia_about_origin(params)]])


def mass_matrix(params: VehicleParams) -> np.ndarray:
    """M = M_RB + M_A [kg, kg m, kg m^2], 6x6."""
    return rigid_body_mass_matrix(params) + params.added_mass_matrix_array


def _constant(matrix: np.ndarray) -> ca.DM:
    """A numeric matrix with its zeros structural, so the graph holds no 0 * x terms."""
    return ca.sparsify(ca.DM(matrix))


def coriolis_matrix(params: VehicleParams, nu):
    """C(nu) = C_RB(nu) + C_A(nu) (Fossen eqs. 3.60 and 6.43); skew-symmetric."""
    rb = params.rigid_body
    m = rb.mass_kg
    nu1, nu2 = nu[0:3], nu[3:6]
    added = params.added_mass_matrix_array
    a = ca.mtimes(_constant(added[:3, :3]), nu1) + ca.mtimes(_constant(added[:3, 3:]), nu2)
    b = ca.mtimes(_constant(added[3:, :3]), nu1) + ca.mtimes(_constant(added[3:, 3:]), nu2)
    c_rb = ca.diagcat(m * skew(nu2), -skew(ca.mtimes(inertia_about_origin(params), nu2)))
    if any(rb.cg_m):
        s_g = ca.DM(_skew_np(rb.cg_m))
        c_rb += ca.vertcat(
            ca.horzcat(ca.DM.zeros(3, 3), -m * ca.mtimes(skew(nu2), s_g)),
            ca.horzcat(m * ca.mtimes(s_g, skew(nu2)), ca.DM.zeros(3, 3)),
        )
    c_a = ca.vertcat(
        ca.horzcat(ca.DM.zeros(3, 3), -skew(a)),
        ca.horzcat(-skew(a), -skew(b)),
    )
    return c_rb + c_a


def damping_matrix(params: VehicleParams, nu):
    """D(nu) = D_L + diag(-quadratic * |nu|) (positive-definite for nu != 0)."""
    quad = params.quadratic_damping.vector()
    return _constant(params.linear_damping_matrix_array) + ca.diag(-quad * ca.fabs(nu))


def sinc(a):
    """sin(a)/a, smooth through a = 0 (series below |a| < 1e-4, exact to rounding)."""
    return ca.if_else(ca.fabs(a) < 1e-4, 1 - a**2 / 6, ca.sin(a) / a)


def _restoring_factored(params: VehicleParams, eta, eta_p, nu, nu_p, variant: Restoring):
    """g(eta) of Fossen eq. 4.6, with a = W r_g - B r_b and h = a_z (`restoring_arms`):
    g = [(W-B) s_th, -(W-B) c_th s_phi, -(W-B) c_th c_phi,
         h_T c_th s_phi - a_y c_th c_phi, h_L s_th + a_x c_th c_phi,
         -a_x c_th s_phi - a_y s_th],
    factored at the scheduling pose eta_p as `variant` says (terms with a zero arm are
    left out of the graph)."""
    if variant is Restoring.NONE:
        return ca.DM.zeros(6, 1)
    w_minus_b = -params.hydrostatics.net_buoyancy_N
    a_x, a_y, h_t, h_l = params.restoring_arms()
    phi_p, th_p = eta_p[3], eta_p[4]
    exact = variant is Restoring.PAPER  # sin at p, scaled by u / u_p below

    def s_phi(coef):
        return coef * ca.sin(phi_p) if exact else coef * sinc(phi_p) * eta[3]

    def s_th(coef):
        return coef * ca.sin(th_p) if exact else coef * sinc(th_p) * eta[4]

    c_phi, c_th = ca.cos(phi_p), ca.cos(th_p)
    k, m, n = s_phi(h_t * c_th), s_th(h_l), 0
    if a_x:
        m, n = m + a_x * c_th * c_phi, n + s_phi(-a_x * c_th)
    if a_y:
        k, n = k - a_y * c_th * c_phi, n + s_th(-a_y)
    g = ca.vertcat(s_th(w_minus_b), s_phi(-w_minus_b * c_th), -w_minus_b * c_th * c_phi, k, m, n)
    if variant is Restoring.PAPER:
        u_p = nu_p[0]
        sign = ca.if_else(u_p >= 0, 1, -1)
        u_guarded = sign * ca.fmax(ca.fabs(u_p), PAPER_U_GUARD)
        return g * (nu[0] / u_guarded)
    return g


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


def embed_controller_state(layout: ControlLayout, state):
    """The controller's `layout.state` -> [nu; eta], with the DOFs it does not predict at 0."""
    return _embed(state, layout.in_rigid_body, RIGID_BODY.size)


def embed_controlled_forces(layout: ControlLayout, tau):
    """The commanded forces -> the 6-vector, zero in the passive rows (the allocation's
    aim there; what it cannot cancel is the plant's business, `model.authority`)."""
    return _embed(tau, layout.controlled, 6)


def reduced_factored_rhs(
    params: VehicleParams,
    layout: ControlLayout,
    state,
    tau,
    p,
    current_ned=None,
    restoring: Restoring = Restoring.SINC,
):
    """The controller's model: the rows of the 6-DOF model for `layout.state`, with the
    DOFs it does not predict held at zero (for the paper's vehicle its roll-free 5-DOF
    model, docs/paper.md §3)."""
    full = factored_rhs(
        params,
        embed_controller_state(layout, state),
        embed_controlled_forces(layout, tau),
        embed_controller_state(layout, p),
        current_ned,
        restoring,
    )
    return full[list(layout.in_rigid_body)]
