"""Equation-error weighted least squares on the plant's own 6-DOF equations.

Per sample k the residual of Fossen's equation (`model.dynamics`, eq. 10.1),

    r_k(theta) = M(theta) (nu_dot_k - nu_c_dot_k) + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) - B T_k,

is built with `dynamics.factored_rhs` on a `Coefficients` whose chosen entries are SX
symbols (theta) and whose others hold the prior vehicle's numbers. Why equation error and
not multiple shooting: with measured velocities and their smoothed derivative the residual
is *linear* in the added mass, the damping derivatives and the net buoyancy, so the
weighted least-squares problem has one closed-form solution (no IPOPT iterations, no
initial guess, no local minima) and its Jacobian is the regressor matrix from which the
standard LSQ covariance follows. Its cost: it trusts the acceleration estimate, so the
navigation must be sampled fast enough for the smoothing derivative (docs/vehicles.md).

The regressor rows come from one CasADi Function (residual Jacobian and value at theta = 0)
mapped over every sample. The solve is `numpy.linalg.lstsq` (SVD) on the whitened rows:
each DOF's row is weighted by 1 / rms(B T) of that DOF (so surge newtons and yaw newton
metres count alike; weighting by the residual's own variance instead let a near noise-free
row pin the coupled added-mass terms to a held parameter's error). Covariance: the
sandwich with each DOF's residual variance, inflated by the residual's autocorrelation
(the smoothing derivative makes neighbouring rows dependent).

Excitation check: a parameter whose term is below `min_share` of every DOF's force it
enters, or whose 95 % half-interval exceeds `max_relative_ci` of its prior magnitude, is
named in a warning, held at its prior and the others are fitted again. The intervals of the
others include what the held priors' own uncertainty (`PRIOR_SIGMA`) moves them by (the
"consider covariance" of estimation theory): a term held at a wrong prior biases the terms it
is correlated with, and the interval says by how much.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from uuv_casadi.errors import UserError
from uuv_casadi.identification.samples import Samples
from uuv_casadi.model.dynamics import coefficients, factored_rhs, rigid_body_mass_matrix
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import allocation_matrix

#: Parameter groups `--params` may name: group -> (the vehicle file's section, its keys).
GROUPS: dict[str, tuple[str, tuple[str, ...]]] = {
    "added_mass": ("added_mass", ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot")),
    "linear_damping": ("linear_damping", ("X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r")),
    "quadratic_damping": (
        "quadratic_damping",
        ("X_uu", "Y_vv", "Z_ww", "K_pp", "M_qq", "N_rr"),
    ),
    "net_buoyancy": ("hydrostatics", ("net_buoyancy_N",)),
    # the CB's displacement from the file's [m, body frame] (the CG is the weighed one)
    "cb_offset": ("hydrostatics", ("cb_offset_x_m", "cb_offset_y_m", "cb_offset_z_m")),
}
DEFAULT_GROUPS = ("added_mass", "linear_damping", "quadratic_damping")
#: Groups whose derivatives are negative in Fossen's signs (M_A, D_L, the quadratic D > 0).
SIGNED = frozenset(DEFAULT_GROUPS)

_DOF = ("surge", "sway", "heave", "roll", "pitch", "yaw")

#: A DOF's weight scale is at least this share of the largest of its kind (force, moment).
FLOOR = 0.01

#: 1-sigma uncertainty of a prior held in the fit, relative to its value (a vehicle file's
#: derivatives are estimates: 30 % is the plant's model-error campaign's order of magnitude).
PRIOR_SIGMA = 0.3

#: 95 % two-sided normal quantile.
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Parameter:
    """One identified number: group, the vehicle file's section and key, its DOF index."""

    group: str
    section: str
    key: str
    dof: int


@dataclass(frozen=True)
class Fit:
    """The result: per parameter prior, estimate (the prior where not identifiable), 95 %
    half-interval (NaN: held at the prior), and whether it was identified; the warnings;
    the normalised singular values of the whitened regressor (1 = best excited)."""

    parameters: tuple[Parameter, ...]
    prior: np.ndarray
    estimate: np.ndarray
    ci95: np.ndarray
    identified: np.ndarray
    warnings: tuple[str, ...]
    singular_values: np.ndarray
    rows: int
    method: str = "equation error"
    refined: Any = None  # output_error.OutputErrorFit, when refined


def parse_groups(text: str | None) -> tuple[str, ...]:
    """`--params`' comma-separated groups; one line naming an unknown one."""
    if text is None:
        return DEFAULT_GROUPS
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    for name in names:
        if name not in GROUPS:
            raise UserError(
                f"--params: unknown group {name!r}; expected some of {', '.join(GROUPS)}"
            )
    if not names:
        raise UserError(f"--params: expected some of {', '.join(GROUPS)}")
    return names


def parameters_of(
    vehicle: VehicleParams, groups: tuple[str, ...], source: str
) -> tuple[Parameter, ...]:
    """The parameters of `groups`; one line when the vehicle states a group as a full matrix
    (only the per-DOF form is identified in this version)."""
    out = []
    for group in groups:
        section, keys = GROUPS[group]
        if group != "net_buoyancy" and getattr(vehicle, section) is None:
            raise UserError(
                f"{source}: {section}: stated as a full matrix; identify needs the per-DOF form"
            )
        out += [Parameter(group, section, key, dof) for dof, key in enumerate(keys)]
    return tuple(out)


def value_of(vehicle: VehicleParams, p: Parameter) -> float:
    """The vehicle file's number of `p` (Fossen's signs; a CB offset: 0, the file's CB)."""
    if p.group == "cb_offset":
        return 0.0
    return float(getattr(getattr(vehicle, p.section), p.key))


def scale_of(vehicle: VehicleParams, p: Parameter, value: float) -> float:
    """What an interval of `p` is judged against: |value|, for a CB offset a tenth of the
    hull's diameter [m] (its prior is 0)."""
    if p.group == "cb_offset":
        return 0.1 * vehicle.rigid_body.diameter_m
    return max(abs(value), 1e-9)


def with_values(vehicle: VehicleParams, parameters, values) -> VehicleParams:
    """`vehicle` with `parameters` set to `values` (the vehicle file's units and signs; a CB
    offset moves the CB as a plant's ``cb_offset_m`` does, `plant_truth`)."""
    from uuv_casadi.scenario.plant_truth import offset_cb

    changes: dict[str, dict[str, float]] = {}
    offset = np.zeros(3)
    for p, v in zip(parameters, values, strict=True):
        if p.group == "cb_offset":
            offset[p.dof] = float(v)
        else:
            changes.setdefault(p.section, {})[p.key] = float(v)
    out = dataclasses.replace(
        vehicle,
        **{s: dataclasses.replace(getattr(vehicle, s), **kv) for s, kv in changes.items()},
    )
    return offset_cb(out, tuple(offset)) if offset.any() else out


def symbolic_coefficients_of(
    prior: VehicleParams, parameters: tuple[Parameter, ...], theta: ca.SX, linear: bool = True
):
    """The prior's coefficients with `parameters` replaced by theta's entries, in the
    factored equations' conventions (M_A = -diag(X_udot..), D_L = -diag(X_u..), the
    quadratic derivatives as they are, W - B = -net buoyancy); M^-1 = I so that
    `factored_rhs` returns the force balance, not the acceleration. A CB offset d moves the
    arms by -B d: with `linear`, B is the file's (the residual stays linear in theta; with
    B - W fitted too the error is Delta B d), else B = W + the fitted B - W (exact)."""
    c = coefficients(prior)
    buoyancy = ca.SX(prior.buoyancy_N)
    if not linear:
        for k, p in enumerate(parameters):
            if p.group == "net_buoyancy":
                buoyancy = prior.weight_N + theta[k]
    added, damping = ca.SX(ca.DM(c.added_mass)), ca.SX(ca.DM(c.linear_damping))
    quadratic = ca.SX(ca.DM(np.reshape(c.quadratic_damping, (-1, 1))))
    net_weight, arms = ca.SX(c.net_weight_N), c.arms
    for k, p in enumerate(parameters):
        if p.group == "added_mass":
            added[p.dof, p.dof] = -theta[k]
        elif p.group == "linear_damping":
            damping[p.dof, p.dof] = -theta[k]
        elif p.group == "quadratic_damping":
            quadratic[p.dof] = theta[k]
        elif p.group == "cb_offset":  # a = W r_g - B r_b: the CB moved by d, -B d
            b = buoyancy
            a_x, a_y, h_t, h_l = arms
            if p.dof == 0:
                a_x = a_x - b * theta[k]
            elif p.dof == 1:
                a_y = a_y - b * theta[k]
            else:
                h_t, h_l = h_t - b * theta[k], h_l - b * theta[k]
            arms = (a_x, a_y, h_t, h_l)
        else:  # W - B, and the arms W r_g - B r_b: affine in B (the slope from the vehicle)
            net_weight = -theta[k]
            nominal = value_of(prior, p)
            slope = np.subtract(with_values(prior, (p,), (nominal + 1.0,)).restoring_arms(), arms)
            arms = tuple(
                arm + k_b * (theta[k] - nominal) for arm, k_b in zip(arms, slope, strict=True)
            )
    common = dict(
        added_mass=added, linear_damping=damping, quadratic_damping=quadratic,
        net_weight_N=net_weight, arms=arms, mass_matrix=None,
    )  # fmt: skip
    balance = dataclasses.replace(c, mass_inverse=ca.SX.eye(6), **common)
    frame = dataclasses.replace(c, mass_inverse=ca.SX(6, 6), **common)
    return balance, frame, ca.DM(rigid_body_mass_matrix(prior)) + added


def regressor(prior: VehicleParams, parameters: tuple[Parameter, ...]) -> ca.Function:
    """(x [nu; eta], tau, current NED, nu_dot) -> (dr/dtheta (6 x n), r at theta = 0 (6)):
    the residual is linear in theta, so these two give it exactly."""
    n = len(parameters)
    theta = ca.SX.sym("theta", n)
    x, tau = ca.SX.sym("x", 12), ca.SX.sym("tau", 6)
    current, nu_dot = ca.SX.sym("current", 3), ca.SX.sym("nu_dot", 6)
    balance, frame, mass = symbolic_coefficients_of(prior, parameters, theta)
    # M^-1 = I: [forces + nu_c_dot]; M^-1 = 0: [nu_c_dot] (the current's term in the body frame)
    forces_plus = factored_rhs(balance, x, tau, x, current)[:6]
    nu_c_dot = factored_rhs(frame, x, tau, x, current)[:6]
    r = ca.mtimes(mass, nu_dot - nu_c_dot) - (forces_plus - nu_c_dot)
    jac = ca.jacobian(r, theta)
    r0 = ca.substitute(r, theta, ca.DM.zeros(n))
    return ca.Function("identify_regressor", [x, tau, current, nu_dot], [jac, r0])


def regressor_rows(prior, parameters, samples: Samples) -> tuple[np.ndarray, np.ndarray]:
    """A (6 N x n) and b (6 N) with residual = A theta - b, rows sample-major, DOF-minor."""
    f = regressor(prior, parameters).map(samples.t.size)
    tau = allocation_matrix(prior.thrusters) @ samples.thrust.T
    x = np.vstack([samples.nu.T, samples.eta.T])
    jac, r0 = f(x, tau, samples.current.T, samples.nu_dot.T)
    n = len(parameters)
    a = np.array(jac).reshape(6, samples.t.size, n).transpose(1, 0, 2).reshape(-1, n)
    b = -np.array(r0).T.reshape(-1)
    return a, b


def correlation_factor(e: np.ndarray) -> float:
    """1 + 2 sum of the residual's autocorrelation up to its first negative lag: how many
    samples one independent one is worth (the smoothing derivative correlates neighbours)."""
    e = e - e.mean()
    var = float(e @ e)
    if var <= 0:
        return 1.0
    total = 1.0
    for lag in range(1, e.size // 2):
        rho = float(e[:-lag] @ e[lag:]) / var
        if rho <= 0:
            break
        total += 2 * rho
    return total


def _solve(a: np.ndarray, b: np.ndarray, weights: np.ndarray):
    """theta minimising sum w (a theta - b)^2, and its covariance by the sandwich
    (A'WA)^-1 A'W S W A (A'WA)^-1, S: each DOF's residual variance times its correlation
    factor (the weights are a scaling, not the inverse variances)."""
    w = np.sqrt(weights)
    theta, *_ = np.linalg.lstsq(a * w[:, None], b * w, rcond=None)
    e = (a @ theta - b).reshape(-1, 6)
    dof = max(e.size - theta.size, 1)
    variance = np.array(
        [float(e[:, i] @ e[:, i]) / dof * 6 * correlation_factor(e[:, i]) for i in range(6)]
    )
    bread = np.linalg.pinv((a * weights[:, None]).T @ a)
    meat = (a * (weights**2 * np.tile(variance, e.shape[0]))[:, None]).T @ a
    return theta, bread @ meat @ bread


def fit(
    prior: VehicleParams,
    parameters: tuple[Parameter, ...],
    samples: Samples,
    max_relative_ci: float = 0.25,
    min_share: float = 0.02,
    refine=None,
) -> Fit:
    """Weighted least squares of `parameters` from `samples`, the prior as the fallback of
    every parameter the log does not excite (see the module's docstring). `refine`
    (`output_error.refine`): the equation-error estimate refined by output error, and the
    excitation check repeated on its intervals, when the samples hold the raw velocities."""
    a, b = regressor_rows(prior, parameters, samples)
    n, m = len(parameters), a.shape[0]
    prior_values = np.array([value_of(prior, p) for p in parameters])
    tau = (b + a @ prior_values).reshape(-1, 6)  # the force the residual balances
    scale = np.sqrt(np.mean(tau**2, axis=0))
    for rows in (slice(0, 3), slice(3, 6)):  # an unactuated DOF: a floor, not a zero
        scale[rows] = np.maximum(scale[rows], FLOOR * scale[rows].max() + 1e-9)
    # each term's share of a DOF's force at the prior, the largest over the DOFs it enters:
    # max_d rms(A_dj theta_j) / scale_d
    terms = np.sqrt(np.mean((a * prior_values).reshape(-1, 6, n) ** 2, axis=0)) / scale[:, None]
    # (B - W and the CB: their prior may be 0, the share of a zero term says nothing)
    share = np.where(
        [p.group in ("net_buoyancy", "cb_offset") for p in parameters], 1.0, terms.max(axis=0)
    )
    where = terms.argmax(axis=0)
    weights = np.tile(1 / scale**2, m // 6)
    free = share >= min_share
    warnings: list[str] = [
        f"{p.section}.{p.key}: not excited by this log (its term is {100 * share[i]:.2g} % "
        f"of the {_DOF[where[i]]} force, below {100 * min_share:g} %); kept at its prior"
        for i, p in enumerate(parameters) if not free[i]
    ]  # fmt: skip

    def equation_error(free: np.ndarray):
        held = ~free
        return (*_solve(a[:, free], b - a[:, held] @ prior_values[held], weights), None)

    theta, ci = _hold_the_poor(equation_error, free, warnings, a, weights, prior, parameters,
                               prior_values, max_relative_ci)  # fmt: skip
    method, refined = "equation error", None
    if refine is not None and samples.nu_raw is not None and free.any():
        found = {}

        def output_error(free: np.ndarray):
            start = prior_values.copy()
            start[free] = equation_error(free)[0]
            result = refine(prior, parameters, samples, start, free)
            usable = result.status == "Solve_Succeeded" and np.isfinite(result.covariance).all()
            if not usable:  # the equation error's answer stands, said so
                found["failed"] = result.status
                return equation_error(free)
            found["fit"] = result
            return result.theta, result.covariance, result.moved

        theta, ci = _hold_the_poor(output_error, free, warnings, a, weights, prior, parameters,
                                   prior_values, max_relative_ci)  # fmt: skip
        method, refined = "output error (multiple shooting) from equation error", found.get("fit")
        if "failed" in found:
            warnings.append(
                f"output error: IPOPT ended {found['failed']} on a candidate set; its "
                "equation-error estimate was used there"
            )
            if refined is None:
                method = "equation error (the output-error refinement did not converge)"
    estimate, interval = prior_values.copy(), np.full(n, np.nan)
    estimate[free], interval[free] = theta, ci
    wa = a * np.sqrt(weights)[:, None]
    norms = np.linalg.norm(wa, axis=0)
    sv = np.linalg.svd(wa / np.where(norms > 0, norms, 1), compute_uv=False)
    return Fit(parameters, prior_values, estimate, interval, free, tuple(warnings), sv / sv[0], m,
               method, refined)  # fmt: skip


def _hold_the_poor(
    solve, free, warnings, a, weights, prior, parameters, prior_values, max_relative_ci
) -> tuple[np.ndarray, np.ndarray]:
    """`solve(free)` -> (theta, covariance, sensitivity to the held or None) repeated, each
    time holding at its prior every
    free parameter whose 95 % half-interval (with the held priors' consider covariance)
    exceeds `max_relative_ci` of its scale; `free` and `warnings` updated in place.
    Returns the last (theta, ci95) of the free ones."""
    while free.any():
        held = ~free
        theta, cov, moved = solve(free)
        # consider covariance: a held parameter is its prior +- PRIOR_SIGMA x |prior| (1 sigma),
        # and its error moves the free ones by `moved` (equation error: -(A_f'WA_f)^-1 A_f'WA_h;
        # output error: the same from its Gauss-Newton Jacobian)
        if moved is None:
            af = a[:, free]
            moved = np.linalg.pinv((af * weights[:, None]).T @ af) @ (
                (af * weights[:, None]).T @ a[:, held]
            )
        cov = cov + (moved * (PRIOR_SIGMA * prior_values[held]) ** 2) @ moved.T
        ci = Z95 * np.sqrt(np.clip(np.diag(cov), 0, None))
        magnitude = np.array(
            [scale_of(prior, parameters[i], prior_values[i]) for i in np.flatnonzero(free)]
        )
        # a derivative of the wrong sign (an added mass making M indefinite, a damping that
        # feeds energy in) is what an unexcited term's estimate looks like on noise
        signed = np.array([parameters[i].group in SIGNED for i in np.flatnonzero(free)])
        wrong = signed & ~(theta < 0)
        poor = (ci > max_relative_ci * magnitude) | wrong
        if not poor.any():
            return theta, ci
        for i in np.flatnonzero(free)[poor]:
            p, j = parameters[i], int(np.flatnonzero(np.flatnonzero(free) == i)[0])
            why = (
                f"its estimate {theta[j]:.4g} has the wrong sign"
                if wrong[j]
                else f"95 % interval +-{ci[j]:.3g} against a prior of {prior_values[i]:.4g}"
            )
            warnings.append(
                f"{p.section}.{p.key}: not excited by this log ({why}); kept at its prior"
            )
        free[np.flatnonzero(free)[poor]] = False
    return np.zeros(0), np.zeros(0)
