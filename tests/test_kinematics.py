"""J(eta) against independent rotation conventions and the Euler-rate definition."""

from __future__ import annotations

import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from uuv_casadi.model.kinematics import euler_rate_matrix, kinematics_matrix, rotation_matrix

angle = st.floats(-3.1, 3.1)
pitch = st.floats(-1.4, 1.4)


def _rot(phi, theta, psi) -> np.ndarray:
    return np.array(ca.DM(rotation_matrix(phi, theta, psi)))


@given(angle, pitch, angle)
@settings(max_examples=60, deadline=None)
def test_rotation_matches_scipy_zyx_and_is_orthonormal(phi, theta, psi):
    expected = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
    rot = _rot(phi, theta, psi)
    np.testing.assert_allclose(rot, expected, atol=1e-12)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == np.float64(1.0) or abs(np.linalg.det(rot) - 1) < 1e-12


@given(angle, pitch, angle, st.lists(st.floats(-1, 1), min_size=3, max_size=3))
@settings(max_examples=40, deadline=None)
def test_euler_rates_reproduce_body_angular_velocity(phi, theta, psi, rates):
    """omega from S(omega) = R^T dR/dt along an Euler-angle path; T(Theta) omega = Theta_dot."""
    angles = np.array([phi, theta, psi])
    theta_dot = np.array(rates)
    h = 1e-6
    r_plus = _rot(*(angles + h * theta_dot))
    r_minus = _rot(*(angles - h * theta_dot))
    s_omega = _rot(*angles).T @ (r_plus - r_minus) / (2 * h)
    omega = np.array([s_omega[2, 1], s_omega[0, 2], s_omega[1, 0]])
    t_theta = np.array(ca.DM(euler_rate_matrix(phi, theta)))
    np.testing.assert_allclose(t_theta @ omega, theta_dot, atol=1e-7)


def test_kinematics_matrix_is_block_diagonal():
    eta = ca.DM([1, 2, 3, 0.1, -0.2, 0.3])
    j = np.array(kinematics_matrix(eta))
    np.testing.assert_allclose(j[:3, :3], _rot(0.1, -0.2, 0.3), atol=1e-15)
    np.testing.assert_allclose(j[:3, 3:], 0)
    np.testing.assert_allclose(j[3:, :3], 0)
