"""Allocation against the paper's closed form and its optimality conditions; the thrust
map and saturation per thruster; the lag against scipy.signal."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from uuv_casadi.discretisation.hold import Hold, Method, discretise
from uuv_casadi.model.layout import PAPER_CONTROL
from uuv_casadi.model.params import Thruster
from uuv_casadi.model.thrusters import (
    allocation_matrix,
    control_layout,
    lag_state_space,
    null_space,
    passive_forces,
    rpm_to_thrust,
    saturate,
    thrust_allocation,
    thrust_to_rpm,
)


def _vectored(vehicle, vertical_y: tuple[float, ...], below_cg_m: float = 0.085, **kw):
    """The paper's vehicle with a BlueROV2-like layout: four horizontal thrusters at 45°,
    `below_cg_m` under the origin, and vertical ones at x = +-0.12 m (or side by side)."""
    c = math.sqrt(0.5)
    units = [
        Thruster("h1", (0.15, -0.1, below_cg_m), (c, c, 0.0)),
        Thruster("h2", (0.15, 0.1, below_cg_m), (c, -c, 0.0)),
        Thruster("h3", (-0.15, -0.1, below_cg_m), (-c, c, 0.0)),
        Thruster("h4", (-0.15, 0.1, below_cg_m), (-c, -c, 0.0)),
    ]
    xs = (0.12, 0.12, -0.12, -0.12) if len(vertical_y) == 4 else (0.0,) * len(vertical_y)
    units += [
        Thruster(f"v{i + 1}", (x, y, 0.0), (0.0, 0.0, 1.0))
        for i, (x, y) in enumerate(zip(xs, vertical_y, strict=True))
    ]
    thr = dataclasses.replace(vehicle.thrusters, units=tuple(units))
    return dataclasses.replace(vehicle, thrusters=thr, **kw)


@pytest.fixture
def heavy(vehicle):
    """Eight thrusters: every DOF actuated."""
    return _vectored(vehicle, (-0.22, 0.22, -0.22, 0.22))


@pytest.fixture
def six(vehicle):
    """Six thrusters, the verticals side by side: roll actuated, pitch only through the
    horizontals' offset below the origin (so it is passive)."""
    controlled = ("surge", "sway", "heave", "roll", "yaw")
    return _vectored(vehicle, (-0.22, 0.22), controlled_dofs=controlled, predicted_dofs=("pitch",))


def test_paper_layout_and_closed_form_allocation(vehicle):
    assert control_layout(vehicle) == PAPER_CONTROL
    b_c = allocation_matrix(vehicle.thrusters)[list(PAPER_CONTROL.controlled), :]
    np.testing.assert_allclose(b_c @ thrust_allocation(vehicle), np.eye(5), atol=1e-12)
    np.testing.assert_array_equal(passive_forces(vehicle), 0.0)


@given(st.lists(st.floats(-1000, 1000), min_size=5, max_size=5))
@settings(max_examples=50, deadline=None)
def test_allocation_equals_paper_closed_form(vehicle, tau):
    """docs/paper.md §4 with tau_q -> -tau_q (the paper counts vertical thrust positive up)."""
    tau_u, tau_v, tau_w, tau_q, tau_r = tau
    l1, l2, l3, l4 = 1.9, 1.6, 1.7, 2.0  # lever arms of models/han2025_uuv.yaml
    tq = -tau_q
    expected = [
        tau_u / 2,
        tau_u / 2,
        (l1 * tau_w - tq) / (l1 + l2),
        (l2 * tau_w + tq) / (l1 + l2),
        (l4 * tau_v - tau_r) / (l3 + l4),
        (l3 * tau_v + tau_r) / (l3 + l4),
    ]
    np.testing.assert_allclose(thrust_allocation(vehicle) @ tau, expected, atol=1e-9)


def test_every_dof_of_an_eight_thruster_vehicle_is_controlled(heavy):
    layout = control_layout(heavy)
    assert layout.controlled == (0, 1, 2, 3, 4, 5) and layout.n_inputs == 6
    b = allocation_matrix(heavy.thrusters)
    np.testing.assert_allclose(b @ thrust_allocation(heavy), np.eye(6), atol=1e-12)


def test_passive_rows_are_least_among_the_exact_solutions(six):
    """Controlled rows exact; the passive pitch moment stationary (and least) over the
    null space of the controlled rows: (B_p Z)' B_p P = 0, and no random null-space
    move lowers it."""
    layout = control_layout(six)
    assert layout.passive == (4,) and layout.predicted == (0, 1, 2, 3, 4, 5)
    b = allocation_matrix(six.thrusters)
    b_c, b_p = b[list(layout.controlled)], b[list(layout.passive)]
    alloc = thrust_allocation(six)
    np.testing.assert_allclose(b_c @ alloc, np.eye(5), atol=1e-12)
    basis = null_space(b_c)
    np.testing.assert_allclose((b_p @ basis).T @ (b_p @ alloc), 0.0, atol=1e-12)
    rng = np.random.default_rng(0)
    tau = rng.normal(0, 20, 5)
    best = np.linalg.norm(b_p @ alloc @ tau)
    for _ in range(200):
        other = alloc @ tau + basis @ rng.normal(0, 5, basis.shape[1])
        assert np.linalg.norm(b_p @ other) >= best - 1e-9
    # The horizontal thrusters sit 8.5 cm below the origin: surge costs 0.085 N m per N.
    np.testing.assert_allclose(passive_forces(six)[0, 0], 0.085, rtol=1e-9)


def test_a_dof_the_thrusters_cannot_command_is_named(vehicle, six):
    with pytest.raises(ValueError, match="cannot produce roll independently"):
        control_layout(dataclasses.replace(vehicle, controlled_dofs=("surge", "roll", "yaw")))
    unstated = dataclasses.replace(six, controlled_dofs=None, predicted_dofs=())
    with pytest.raises(
        ValueError, match=r"cannot command pitch independently.*rank 5 < 6.*state controlled_dofs"
    ):
        control_layout(unstated)


def test_pitch_sign_bow_down_thrust_pitches_nose_down(vehicle):
    b = allocation_matrix(vehicle.thrusters)
    bow = [u.name for u in vehicle.thrusters.units].index("T4")
    assert b[4, bow] < 0  # M = z F_x - x F_z < 0 for x > 0, F_z > 0 (down)


def test_lag_step_response_matches_scipy(vehicle):
    lag = vehicle.thrusters.lag
    a, b, c = lag_state_space(lag)
    dt = 0.05
    t = np.arange(0, 20, dt)
    _, expected = signal.step(signal.TransferFunction([lag.gain], [1, lag.a1, lag.a0]), T=t)
    d = discretise(a, b, dt, Hold.ZOH, Method.EXACT)
    x = np.zeros(2)
    response = []
    for _ in t:
        response.append((c @ x).item())
        x = d.A @ x + d.B0[:, 0]
    np.testing.assert_allclose(response, expected, atol=1e-6)
    assert lag.dc_gain == pytest.approx(0.56 / 0.57)
    assert -(c @ np.linalg.solve(a, b)).item() == pytest.approx(0.56 / 0.57)
    assert lag.natural_frequency_rad_s == pytest.approx(0.755, abs=1e-3)
    assert lag.damping_ratio == pytest.approx(0.755, abs=1e-3)


def test_thrust_rpm_map_round_trip_and_rating(vehicle):
    thr = vehicle.thrusters
    rated = np.full(len(thr.units), thr.rated_rpm)
    np.testing.assert_allclose(np.array(rpm_to_thrust(thr, rated)).ravel(), thr.max_thrust_N)
    for t in (-600.0, -12.5, 0.0, 3.0, 599.0):
        back = rpm_to_thrust(thr, thrust_to_rpm(thr, np.full(len(thr.units), t)))
        np.testing.assert_allclose(np.array(back).ravel(), t, atol=1e-9)


def test_asymmetric_thrusters_map_saturate_and_round_trip(vehicle):
    """A T200-like unit: 51 N forward, 40 N reverse at the same rated rpm."""
    units = tuple(
        dataclasses.replace(u, forward_max_N=51.0, reverse_max_N=40.0)
        for u in vehicle.thrusters.units
    )
    thr = dataclasses.replace(vehicle.thrusters, units=units, max_thrust_N=None)
    n = len(units)
    assert not thr.symmetric
    rated = np.full(n, thr.rated_rpm)
    np.testing.assert_allclose(np.array(rpm_to_thrust(thr, rated)).ravel(), 51.0)
    np.testing.assert_allclose(np.array(rpm_to_thrust(thr, -rated)).ravel(), -40.0)
    for t in (-39.0, -1.0, 0.0, 2.0, 50.0):
        back = rpm_to_thrust(thr, thrust_to_rpm(thr, np.full(n, t)))
        np.testing.assert_allclose(np.array(back).ravel(), t, atol=1e-9)
    cmd = np.array([100.0, -100.0, 20.0, -20.0, np.nan, 0.0])
    got = np.array(saturate(ca.DM(cmd), ca.DM(thr.lower_N), ca.DM(thr.upper_N))).ravel()
    np.testing.assert_array_equal(got, [51.0, -40.0, 20.0, -20.0, 0.0, 0.0])
