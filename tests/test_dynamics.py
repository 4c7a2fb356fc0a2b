"""The 6-DOF model against conservation laws, steady states and the paper's equations."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from uuv_casadi.model.dynamics import (
    coriolis_matrix,
    mass_matrix,
    reduced_factored_rhs,
    vehicle_rhs,
)
from uuv_casadi.model.layout import RIGID_BODY
from uuv_casadi.model.plant import build_plant

from .paper_equations import paper_reduced_rhs

vec = st.lists(st.floats(-2, 2), min_size=6, max_size=6)


def _rhs_function(params):
    x = ca.SX.sym("x", 12)
    tau = ca.SX.sym("tau", 6)
    cur = ca.SX.sym("c", 3)
    return ca.Function("f", [x, tau, cur], [vehicle_rhs(params, x, tau, cur)])


def _no_restoring(params):
    hs = dataclasses.replace(
        params.hydrostatics, net_buoyancy_N=0.0, gm_longitudinal_m=0.0, gm_transverse_m=0.0
    )
    return dataclasses.replace(params, hydrostatics=hs)


@given(vec)
@settings(max_examples=60, deadline=None)
def test_coriolis_does_no_work(vehicle, nu):
    nu = np.array(nu)
    c = np.array(ca.DM(coriolis_matrix(vehicle, ca.DM(nu))))
    assert abs(nu @ c @ nu) < 1e-9 * (1 + np.abs(c).max())
    np.testing.assert_allclose(c, -c.T, atol=1e-9)


def test_unforced_kinetic_energy_never_increases(vehicle):
    params = _no_restoring(vehicle)
    f = _rhs_function(params)
    m = mass_matrix(params)
    x0 = np.concatenate([[1.5, -0.8, 0.6, 0.4, -0.3, 0.5], [0, 0, 10, 0.1, 0.2, 0.3]])
    sol = solve_ivp(
        lambda t, x: np.array(f(x, np.zeros(6), np.zeros(3))).ravel(),
        (0, 60),
        x0,
        rtol=1e-10,
        atol=1e-12,
        dense_output=True,
    )
    times = np.linspace(0, 60, 600)
    energy = [0.5 * nu @ m @ nu for nu in sol.sol(times)[:6].T]
    assert np.all(np.diff(energy) <= 1e-9 * energy[0])
    assert energy[-1] < 0.01 * energy[0]


def test_steady_surge_speed_is_root_of_damping_polynomial(vehicle):
    f = _rhs_function(_no_restoring(vehicle))
    thrust = 1000.0
    sol = solve_ivp(
        lambda t, x: np.array(f(x, [thrust, 0, 0, 0, 0, 0], np.zeros(3))).ravel(),
        (0, 200),
        np.zeros(12),
        rtol=1e-10,
        atol=1e-12,
    )
    roots = np.roots([-vehicle.quadratic_damping.X_uu, -vehicle.linear_damping.X_u, -thrust])
    expected = roots[roots > 0].item()
    assert sol.y[0, -1] == pytest.approx(expected, rel=1e-8)


def test_positively_buoyant_vehicle_rises_at_balance_speed(vehicle):
    f = _rhs_function(vehicle)
    sol = solve_ivp(
        lambda t, x: np.array(f(x, np.zeros(6), np.zeros(3))).ravel(),
        (0, 200),
        np.concatenate([np.zeros(6), [0, 0, 200, 0, 0, 0]]),
        rtol=1e-10,
        atol=1e-12,
    )
    fb = vehicle.hydrostatics.net_buoyancy_N
    roots = np.roots([-vehicle.quadratic_damping.Z_ww, -vehicle.linear_damping.Z_w, -fb])
    assert sol.y[2, -1] == pytest.approx(-roots[roots > 0].item(), rel=1e-8)  # w < 0: rising
    assert abs(sol.y[10, -1]) < 1e-9  # no pitch from pure heave


def test_vehicle_drifts_with_the_current(vehicle):
    """Neutrally buoyant, unforced, moving with the water: no relative motion, no force."""
    params = _no_restoring(vehicle)
    f = _rhs_function(params)
    current = np.array([0.2, -0.15, 0.0])
    psi = 0.7
    rot = np.array([[np.cos(psi), -np.sin(psi), 0], [np.sin(psi), np.cos(psi), 0], [0, 0, 1]])
    nu = np.concatenate([rot.T @ current, np.zeros(3)])
    x = np.concatenate([nu, [0, 0, 5, 0, 0, psi]])
    x_dot = np.array(f(x, np.zeros(6), current)).ravel()
    np.testing.assert_allclose(x_dot[RIGID_BODY.nu], 0, atol=1e-12)
    np.testing.assert_allclose(x_dot[RIGID_BODY.position], current, atol=1e-12)


@given(
    st.lists(st.floats(-1.5, 1.5), min_size=5, max_size=5),
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.floats(-0.6, 0.6),
    st.floats(-3.1, 3.1),
    st.lists(st.floats(-1000, 1000), min_size=5, max_size=5),
)
@settings(max_examples=80, deadline=None)
def test_reduced_model_equals_paper_equations(vehicle, vel, pos, theta, psi, tau):
    x = np.array([*vel, *pos, theta, psi])
    tau = np.array(tau)
    ours = np.array(ca.DM(reduced_factored_rhs(vehicle, ca.DM(x), ca.DM(tau), ca.DM(x)))).ravel()
    np.testing.assert_allclose(ours, paper_reduced_rhs(vehicle, x, tau), rtol=1e-10, atol=1e-10)


def test_plant_jacobian_matches_central_differences(vehicle):
    plant = build_plant(vehicle)
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(0, 0.5, 12), rng.uniform(200, 1200, 12)])
    t_cmd = rng.uniform(100, 500, 6)
    current = np.array([0.2, 0.1, 0.0])
    xs = ca.SX.sym("x", plant.n_states)
    jac = ca.Function("J", [xs], [ca.jacobian(plant.rhs(xs, t_cmd, current), xs)])
    analytic = np.array(jac(x))
    h = 1e-6
    numeric = np.zeros_like(analytic)
    for i in range(plant.n_states):
        e = np.zeros(plant.n_states)
        e[i] = h * max(1.0, abs(x[i]))
        numeric[:, i] = (
            np.array(plant.rhs(x + e, t_cmd, current)) - np.array(plant.rhs(x - e, t_cmd, current))
        ).ravel() / (2 * e[i])
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-7)
