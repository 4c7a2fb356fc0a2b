"""Allocation against the paper's closed form; the lag against scipy.signal."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from uuv_casadi.discretisation.hold import Hold, Method, discretise
from uuv_casadi.model.thrusters import (
    CONTROLLED_DOFS,
    allocation_matrix,
    allocation_pinv,
    lag_state_space,
    rpm_to_thrust,
    thrust_to_rpm,
)


def test_allocation_right_inverse(vehicle):
    b_c = allocation_matrix(vehicle.thrusters)[list(CONTROLLED_DOFS), :]
    np.testing.assert_allclose(b_c @ allocation_pinv(vehicle.thrusters), np.eye(5), atol=1e-12)


@given(st.lists(st.floats(-1000, 1000), min_size=5, max_size=5))
@settings(max_examples=50, deadline=None)
def test_allocation_equals_paper_closed_form(vehicle, tau):
    """PAPER.md §4 with tau_q -> -tau_q (the paper counts vertical thrust positive up)."""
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
    np.testing.assert_allclose(allocation_pinv(vehicle.thrusters) @ tau, expected, atol=1e-9)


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
    assert float(rpm_to_thrust(thr, thr.rated_rpm)) == pytest.approx(thr.max_thrust_N)
    for t in (-600.0, -12.5, 0.0, 3.0, 599.0):
        assert float(rpm_to_thrust(thr, thrust_to_rpm(thr, t))) == pytest.approx(t, abs=1e-9)
