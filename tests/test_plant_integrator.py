"""The plant integrator: RK4 on steps no longer than `plant_step_s`, checked against
scipy's adaptive solver and against the same period flown in pieces."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from uuv_casadi.model.plant import build_plant
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.plant_integrator import PlantIntegrator

from .conftest import ROOT


@pytest.fixture(scope="module")
def plant():
    return build_plant(load_scenario(ROOT / "configs" / "paper_docking.yaml").vehicle)


def _start(plant):
    x = np.zeros(plant.n_states)
    x[plant.layout["z"]] = 13.0
    x[plant.layout["u"]] = 0.4
    x[plant.layout["psi"]] = 0.3
    thrust_start = np.linspace(20.0, 80.0, plant.n_thrusters)  # no sign change: rpm ~ sqrt(T)
    return x, thrust_start, 0.5 * thrust_start + 10.0, np.array([0.2, -0.1, 0.0])


def _reference(plant, x, t0_thrust, t1_thrust, current, dt):
    """scipy's RK45 at rtol 1e-11 on the same ODE (thrust ramped over [0, dt])."""
    import casadi as ca

    xs, ts = ca.SX.sym("x", plant.n_states), ca.SX.sym("T", plant.n_thrusters)
    rhs = ca.Function("rhs", [xs, ts], [plant.rhs(xs, ts, ca.DM(current))])

    def f(t, y):
        return np.asarray(rhs(y, t0_thrust + (t / dt) * (t1_thrust - t0_thrust))).ravel()

    sol = solve_ivp(f, (0.0, dt), x, method="RK45", rtol=1e-11, atol=1e-11, dense_output=True)
    return sol.sol


@pytest.mark.parametrize("dt, outputs", [(0.25, 5), (0.1, 2), (0.1, 1)])
def test_grid_matches_an_adaptive_solver(plant, dt, outputs):
    """RK4 at h <= 0.02 s is within 2e-6 of the adaptive solution at every output (it
    measures 5e-8 .. 1.0e-6 on these cases; the states are O(1-10)). The step counts once
    given to CasADi per output (it takes them per period: steps of 0.025 s and 0.05 s)
    were 2.5e-6 and 5.2e-6 off on the two grids."""
    x, t0, t1, current = _start(plant)
    grid = PlantIntegrator(plant, 0.02).advance_grid(x, t0, t1, current, dt, outputs)
    exact = _reference(plant, x, t0, t1, current, dt)
    for k in range(outputs):
        truth = exact((k + 1) * dt / outputs)
        np.testing.assert_allclose(grid[:, k], truth, rtol=0, atol=2e-6)


def test_grid_equals_the_period_flown_in_pieces(plant):
    """Outputs on a grid agree with the period flown in pieces: one call over 0.25 s with
    five outputs and five calls over 0.05 s each (both RK4 with steps <= 0.02 s; CasADi
    may place one step more per interval on the grid) differ by 1e-8, well inside 5e-7;
    one step of 0.05 s per output (the old count) was 5e-6 away."""
    x, t0, t1, current = _start(plant)
    integrator = PlantIntegrator(plant, 0.02)
    grid = integrator.advance_grid(x, t0, t1, current, 0.25, 5)
    state = x
    for k in range(5):
        a, b = t0 + (k / 5) * (t1 - t0), t0 + ((k + 1) / 5) * (t1 - t0)
        state = integrator.advance(state, a, b, current, 0.05)
        np.testing.assert_allclose(grid[:, k], state, rtol=0, atol=5e-7)
