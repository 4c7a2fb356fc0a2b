"""ZOH/FOH against scipy.signal.cont2discrete; the series' order by halving dt."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal
from scipy.linalg import expm

from uuv_casadi.discretisation.hold import Hold, Method, discretise


def _random_system(seed: int, kind: str):
    rng = np.random.default_rng(seed)
    n, m = rng.integers(2, 7), rng.integers(1, 4)
    if kind == "stable":
        a = rng.normal(size=(n, n))
        a -= (np.abs(np.linalg.eigvals(a).real).max() + 0.1) * np.eye(n)
    else:  # marginally stable: integrators and undamped oscillators, rotated
        blocks = []
        for _ in range(n // 2):
            w = rng.uniform(0.2, 2.0)
            blocks.append(np.array([[0, w], [-w, 0]]))
        a = np.zeros((n, n))
        for i, blk in enumerate(blocks):
            a[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = blk
        t = rng.normal(size=(n, n)) + 3 * np.eye(n)
        a = t @ a @ np.linalg.inv(t)
    return a, rng.normal(size=(n, m))


@given(st.integers(0, 10_000), st.sampled_from(["stable", "marginal"]), st.floats(0.05, 0.5))
@settings(max_examples=30, deadline=None)
def test_exact_zoh_and_foh_match_scipy(seed, kind, dt):
    a, b = _random_system(seed, kind)
    c, d = np.eye(a.shape[0]), np.zeros_like(b)
    ad, bd, *_ = signal.cont2discrete((a, b, c, d), dt, "zoh")
    zoh = discretise(a, b, dt, Hold.ZOH, Method.EXACT)
    np.testing.assert_allclose(zoh.A, ad, atol=1e-10)
    np.testing.assert_allclose(zoh.B0, bd, atol=1e-10)
    np.testing.assert_allclose(zoh.B1, 0)
    # scipy's FOH state is xi = x - B1 u (see uuv_casadi.discretisation.hold).
    ad, bd, _, dd, _ = signal.cont2discrete((a, b, c, d), dt, "foh")
    foh = discretise(a, b, dt, Hold.FOH, Method.EXACT)
    np.testing.assert_allclose(foh.A, ad, atol=1e-10)
    np.testing.assert_allclose(foh.B0 + foh.A @ foh.B1, bd, atol=1e-10)
    np.testing.assert_allclose(c @ foh.B1, dd, atol=1e-10)


def test_foh_is_exact_for_a_ramp_input():
    """An input linear in time is reproduced exactly by FOH (checked by the matrix exponential)."""
    a, b = _random_system(7, "stable")
    n, m = b.shape
    dt = 0.3
    u0, u1 = np.ones(m), -np.ones(m) * 0.5
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n], big[:n, n : n + m], big[n : n + m, n + m :] = a, b, np.eye(m) / dt
    x0 = np.arange(n, dtype=float)
    z = expm(big * dt) @ np.concatenate([x0, u0, u1 - u0])
    foh = discretise(a, b, dt, Hold.FOH, Method.EXACT)
    np.testing.assert_allclose(foh.A @ x0 + foh.B0 @ u0 + foh.B1 @ u1, z[:n], atol=1e-11)


@pytest.mark.parametrize(("hold", "order"), [(Hold.ZOH, 2), (Hold.FOH, 3)])
def test_series_one_step_error_order(hold, order):
    a, b = _random_system(11, "stable")
    n, m = b.shape
    x0 = np.linspace(-1, 1, n)
    u_rate = np.linspace(1, 2, m)  # smooth input: u(t) = u0 + u_rate t
    errors = []
    for dt in (0.04, 0.02, 0.01):
        u0, u1 = np.ones(m), np.ones(m) + u_rate * dt
        if hold is Hold.ZOH:
            u1 = u0
        exact = discretise(a, b, dt, hold, Method.EXACT)
        series = discretise(a, b, dt, hold, Method.SERIES)
        step = [d.A @ x0 + d.B0 @ u0 + d.B1 @ u1 for d in (exact, series)]
        errors.append(np.linalg.norm(step[0] - step[1]))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(np.log2(ratios), order, atol=0.15)


def test_bad_step_is_rejected():
    with pytest.raises(ValueError, match="dt must be positive"):
        discretise(np.eye(2), np.ones((2, 1)), -0.1, Hold.ZOH, Method.EXACT)
