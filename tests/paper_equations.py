"""docs/paper.md §3's reduced 5-DOF equations, typed out independently of the package's code.

Used as the independent truth for the factored 6-DOF model and its QLPV form.
"""

from __future__ import annotations

import numpy as np

from uuv_casadi.model.params import VehicleParams


def paper_reduced_rhs(params: VehicleParams, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """x = [u, v, w, q, r, x, y, z, theta, psi], tau = [tau_u, tau_v, tau_w, tau_q, tau_r]."""
    u, v, w, q, r, _, _, _, th, psi = x
    m = params.rigid_body.mass_kg
    _, iy, iz = params.rigid_body.inertia_kg_m2
    am, ld, qd = params.added_mass, params.linear_damping, params.quadratic_damping
    w_minus_b = -params.hydrostatics.net_buoyancy_N
    rho_g_v = params.buoyancy_N
    gml = params.hydrostatics.gm_longitudinal_m
    du = (
        -(m - am.Z_wdot) * w * q
        + (m - am.Y_vdot) * v * r
        + (ld.X_u + qd.X_uu * abs(u)) * u
        - w_minus_b * np.sin(th)
        + tau[0]
    ) / (m - am.X_udot)
    dv = (-(m - am.X_udot) * u * r + (ld.Y_v + qd.Y_vv * abs(v)) * v + tau[1]) / (m - am.Y_vdot)
    dw = (
        (m - am.X_udot) * u * q + (ld.Z_w + qd.Z_ww * abs(w)) * w + w_minus_b * np.cos(th) + tau[2]
    ) / (m - am.Z_wdot)
    dq = (
        (am.X_udot - am.Z_wdot) * u * w
        + (ld.M_q + qd.M_qq * abs(q)) * q
        - rho_g_v * gml * np.sin(th)
        + tau[3]
    ) / (iy - am.M_qdot)
    dr = ((am.Y_vdot - am.X_udot) * u * v + (ld.N_r + qd.N_rr * abs(r)) * r + tau[4]) / (
        iz - am.N_rdot
    )
    cps, sps, cth, sth = np.cos(psi), np.sin(psi), np.cos(th), np.sin(th)
    dx = cps * cth * u - sps * v + cps * sth * w
    dy = sps * cth * u + cps * v + sps * sth * w
    dz = -sth * u + cth * w
    return np.array([du, dv, dw, dq, dr, dx, dy, dz, q, r / cth])
