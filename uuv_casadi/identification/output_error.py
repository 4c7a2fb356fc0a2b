"""Output-error refinement of the equation-error estimate: multiple shooting with IPOPT.

Why: the equation error (`equation_error.fit`) puts the *measured* velocities and their
differentiated derivative into the regressors. With the navigation's noise those
regressors are noisy, and least squares on noisy regressors is biased (errors in
variables: the added masses shrink towards zero by var(noise) / var(signal) of the
smoothed derivative, about 16 % for the scenario's 5 mm/s navigation noise). Output error
treats the velocities as what they are, measurements of the state of the plant's own
equations: the parameters theta and the body velocity at the start of each segment of
`segment_s` seconds are the unknowns; each segment is simulated from its start with the
logged thrust, attitude and current (RK4, `casadi.simpleRK`, on `dynamics.factored_rhs`
with theta symbolic); the cost is the whitened distance of the simulation to the measured
velocities, sum_k sum_d ((nu_sim,kd - nu_meas,kd) / sigma_d)^2. Noise then enters the
measurement equation only and the estimate is consistent. It is nonlinear in theta, so it
is started from the equation-error solution (one closed-form solve) and solved by IPOPT
(exact Hessian, a few iterations). Each segment's start is free ("multiple shooting"
without continuity constraints): the simulation never runs longer than `segment_s`, so an
unmodelled input (the thrust between its samples, the current estimate's error) cannot
accumulate over the log.

sigma_d: each DOF's measurement noise, estimated from the log itself (the rms of the raw
velocity about its Savitzky-Golay smoothing, `Samples.nu_sigma`).

Intervals: the Gauss-Newton covariance of the whitened residuals, sandwiched with each
DOF's residual variance inflated by the residual's autocorrelation (an unmodelled input
makes neighbouring residuals dependent), with the segment starts marginalised (Schur
complement); `equation_error` adds the held priors' consider covariance as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from uuv_casadi.identification.equation_error import (
    Parameter,
    correlation_factor,
    scale_of,
    symbolic_coefficients_of,
)
from uuv_casadi.identification.samples import Samples
from uuv_casadi.model.dynamics import factored_rhs
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import allocation_matrix

#: Length of a shooting segment [s] (at least `MIN_STEPS` samples).
SEGMENT_S = 10.0
MIN_STEPS = 8
#: RK4 steps per sample interval.
SUBSTEPS = 2


@dataclass(frozen=True)
class OutputErrorFit:
    """theta of the free parameters, their covariance, IPOPT's status, the whitened cost
    at the start and at the solution, the number of segments and residual rows, the
    sensitivity of theta to the held priors, the whitened residual's rms and its
    autocorrelation factor per state ([nu; phi, theta, psi])."""

    theta: np.ndarray
    covariance: np.ndarray
    status: str
    cost_start: float
    cost: float
    segments: int
    rows: int
    moved: np.ndarray  # d theta_free / d theta_held (free x held)
    residual_rms: tuple[float, ...]  # per DOF, in units of its noise sigma (1: white noise)
    autocorrelation: tuple[float, ...]  # per DOF, the variance inflation of the intervals


def _dynamics(prior: VehicleParams, parameters: tuple[Parameter, ...], theta: ca.SX):
    """(x = [nu (6); phi, theta, psi], p = [tau (6); current NED (3); theta]) -> x_dot: the
    body velocities and the attitude (the restoring and the current's body components
    need it; the position enters nothing), theta symbolic."""
    x, tau, current = ca.SX.sym("x", 9), ca.SX.sym("tau", 6), ca.SX.sym("current", 3)
    balance, frame, mass = symbolic_coefficients_of(prior, parameters, theta, linear=False)
    full = ca.vertcat(x[:6], ca.DM.zeros(3, 1), x[6:9])  # [nu; eta], the position unused
    forces_plus = factored_rhs(balance, full, tau, full, current)  # M^-1 = I
    nu_c_dot = factored_rhs(frame, full, tau, full, current)[:6]
    nu_dot = nu_c_dot + ca.solve(mass, forces_plus[:6] - nu_c_dot)
    return ca.Function(
        "oe_rhs", [x, ca.vertcat(tau, current, theta)], [ca.vertcat(nu_dot, forces_plus[9:12])]
    )


def _segments(t: np.ndarray, segment_s: float) -> list[slice]:
    """Consecutive runs of samples, each as many samples as the first `segment_s` seconds
    hold (one count, so one mapped Function serves them all); the remainder is left out."""
    steps = max(MIN_STEPS, int(np.searchsorted(t, t[0] + segment_s)))
    return [slice(i, i + steps) for i in range(0, t.size - steps + 1, steps)]


def refine(
    prior: VehicleParams,
    parameters: tuple[Parameter, ...],
    samples: Samples,
    start: np.ndarray,
    free: np.ndarray,
    segment_s: float = SEGMENT_S,
) -> OutputErrorFit:
    """Output-error estimate of `parameters[free]` from `samples`, started at `start` (every
    parameter's value: the equation-error estimate where free, the prior where held)."""
    n = len(parameters)
    theta = ca.SX.sym("theta", n)
    f = _dynamics(prior, parameters, theta)
    step = ca.simpleRK(f, SUBSTEPS, 4)  # (x0, p, h) -> x(h)
    segments = _segments(samples.t, segment_s)
    steps = segments[0].stop - segments[0].start
    tau = (allocation_matrix(prior.thrusters) @ samples.thrust.T).T
    # the thrust over an interval: the mean of its ends (the units' lag makes it smooth)
    tau_mid = 0.5 * (tau[:-1] + tau[1:])
    p_all = np.hstack([tau_mid, samples.current[:-1]])  # (N-1) x 9
    h_all = np.diff(samples.t)

    nu0, p_k, h_k = ca.MX.sym("x0", 9), ca.MX.sym("p", 9), ca.MX.sym("h")
    th = ca.MX.sym("theta", n)
    p_seq, h_seq = ca.MX.sym("p", 9, steps - 1), ca.MX.sym("h", 1, steps - 1)
    accumulate = ca.Function(
        "oe_step", [nu0, p_k, h_k, th], [step(nu0, ca.vertcat(p_k, th), h_k)]
    ).mapaccum(steps - 1)
    trajectory = ca.horzcat(nu0, accumulate(nu0, p_seq, h_seq, th))
    segment = ca.Function("oe_segment", [nu0, p_seq, h_seq, th], [trajectory])
    m = len(segments)
    mapped = segment.map(m, "serial")

    p_in = np.hstack([p_all[s.start : s.stop - 1].T for s in segments])
    h_in = np.hstack([h_all[s.start : s.stop - 1][None, :] for s in segments])
    states = np.hstack([samples.nu_raw, samples.eta[:, 3:6]])  # measured [nu; attitude]
    measured = np.hstack([states[s].T for s in segments])  # 9 x (m steps)
    sigma = np.asarray(samples.nu_sigma, dtype=float)[:, None]  # 9: nu and the attitude

    free_idx = np.flatnonzero(free)
    # theta_free = start + magnitude s: every unknown of order 1 (a CB offset's scale: a tenth
    # of the hull's diameter, its start may be ~0)
    magnitude = np.array([scale_of(prior, parameters[i], start[i]) for i in free_idx])
    s = ca.MX.sym("s", free_idx.size)
    starts = ca.MX.sym("starts", 9, m)
    held_idx = np.flatnonzero(~free)
    held = ca.MX.sym("held", held_idx.size)  # the held priors: a parameter of the NLP
    theta_mx = ca.MX(ca.DM(start))
    for j, i in enumerate(held_idx):
        theta_mx[int(i)] = held[j]
    for j, i in enumerate(free_idx):
        theta_mx[int(i)] = start[i] + magnitude[j] * s[j]
    simulated = mapped(starts, ca.DM(p_in), ca.DM(h_in), ca.repmat(theta_mx, 1, m))
    residual = ca.reshape((simulated - ca.DM(measured)) / ca.DM(sigma), -1, 1)
    z = ca.vertcat(s, ca.reshape(starts, -1, 1))
    cost = 0.5 * ca.sumsqr(residual)
    jacobian = ca.jacobian(residual, z)
    # the Gauss-Newton Hessian lam_f J'J of the least-squares cost (positive semi-definite,
    # no second derivatives of the simulation): IPOPT's Hessian of the Lagrangian
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", 0)
    gauss_newton = ca.Function(
        "oe_hess", [z, held, lam_f, lam_g], [ca.triu(lam_f * ca.mtimes(jacobian.T, jacobian))]
    )
    solver = ca.nlpsol(
        "oe", "ipopt", {"x": z, "p": held, "f": cost},
        {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
         "ipopt.max_iter": 100, "ipopt.tol": 1e-8, "hess_lag": gauss_newton},
    )  # fmt: skip
    firsts = states[[sg.start for sg in segments]]  # the starts: as measured
    z0 = np.concatenate([np.zeros(free_idx.size), firsts.ravel()])
    cost_of = ca.Function("oe_cost", [z, held], [cost])
    answer = solver(x0=z0, p=start[held_idx])
    status = solver.stats()["return_status"]
    z_opt = np.array(answer["x"]).ravel()
    if status != "Solve_Succeeded" or not np.isfinite(z_opt).all():
        nan = np.full((free_idx.size, free_idx.size), np.nan)
        return OutputErrorFit(
            np.full(free_idx.size, np.nan), nan, status, np.nan, np.nan, m, 0,
            np.zeros((free_idx.size, held_idx.size)), (), (),
        )  # fmt: skip

    jac = ca.Function("oe_jac", [z, held], [jacobian, residual, ca.jacobian(residual, held)])
    j_mat, r_vec, j_held = (np.array(v) for v in jac(z_opt, start[held_idx]))
    r_vec = r_vec.ravel()
    # sandwich: each state's residual variance x its autocorrelation factor (rows state-minor)
    e = r_vec.reshape(-1, 9)
    dof = max(e.size - z_opt.size, 1)
    factors = [correlation_factor(e[:, d]) for d in range(9)]
    variance = np.array([float(e[:, d] @ e[:, d]) / dof * 9 * factors[d] for d in range(9)])
    weights = np.tile(variance, e.shape[0])
    bread = np.linalg.pinv(j_mat.T @ j_mat)
    full = bread @ ((j_mat * weights[:, None]).T @ j_mat) @ bread
    k = free_idx.size
    scale = magnitude  # d theta / d s
    cov = full[:k, :k] * np.outer(scale, scale)
    # what a held prior's error moves the free ones by (the consider covariance's sensitivity)
    moved = -(bread @ (j_mat.T @ j_held))[:k] * scale[:, None]
    theta_free = start[free_idx] + magnitude * z_opt[:k]
    rms = tuple(float(v) for v in np.sqrt(np.mean(e**2, axis=0)))
    at = start[held_idx]
    return OutputErrorFit(
        theta_free, cov, status, float(cost_of(z0, at)), float(cost_of(z_opt, at)), m,
        r_vec.size, moved, rms, tuple(float(f) for f in factors),
    )  # fmt: skip
