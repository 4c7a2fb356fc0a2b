"""6-DOF vehicle dynamics in Fossen's form, written once in *factored* form.

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau,   eta_dot = J(eta) nu,

with nu_r = nu - nu_c the velocity relative to an irrotational current that is
constant in NED (Fossen 2011, eq. 10.1 and Property 10.1): M = M_RB + M_A with the CG at
r_g (eq. 3.44), C_RB parametrised independently of the linear velocity (eq. 3.60),
C_A of a general symmetric M_A (eq. 6.43), D = D_L + diag(quadratic |nu_r|), and the
restoring g(eta) of eq. 4.6 for any CG and CB.

The equations read their numbers from `Coefficients`: built from a `VehicleParams` they are
numbers (`coefficients`, the graph holds them as constants, zeros structural), built by
`symbolic_coefficients` they are SX symbols packed in one vector theta (`coefficient_values`
packs a vehicle's numbers into it), so one Function serves every vehicle of one structure
(the simulation's plant under model error, `model.plant.parametric_plant`).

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

from dataclasses import dataclass
from enum import Enum
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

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


def buoyancy_centre(params: VehicleParams) -> tuple[float, float, float, float]:
    """(x_b, y_b, z_T, z_L) [m]: the CB's position, with z for roll (T) and pitch (L); with
    the metacentric shorthand r_b = r_g - GM e_z, GM_T for roll and GM_L for pitch."""
    hs, r_g = params.hydrostatics, params.rigid_body.cg_m
    if hs.cb_m is not None:
        return hs.cb_m[0], hs.cb_m[1], hs.cb_m[2], hs.cb_m[2]
    return r_g[0], r_g[1], r_g[2] - hs.gm_transverse_m, r_g[2] - hs.gm_longitudinal_m


@dataclass(frozen=True, eq=False)
class Coefficients:
    """The numbers the equations of this module use: numbers (`coefficients`) or SX
    symbols (`symbolic_coefficients`). Units as `VehicleParams` states them."""

    mass_kg: Any  # m [kg]
    cg_m: Any  # r_g [m] (3)
    inertia_origin: Any  # I_o = I_g - m S(r_g)^2 [kg m^2] (3 x 3)
    added_mass: Any  # M_A (6 x 6)
    linear_damping: Any  # D_L (6 x 6)
    quadratic_damping: Any  # the quadratic derivatives (6)
    mass_matrix: Any  # M = M_RB + M_A (numbers: solved for the acceleration) or None
    mass_inverse: Any  # M^-1 (symbols: multiplied) or None
    net_weight_N: Any  # W - B [N]
    arms: tuple[Any, Any, Any, Any]  # (a_x, a_y, h_T, h_L) [N m], `restoring_arms`
    buoyancy_centre: tuple[Any, Any, Any, Any]  # (x_b, y_b, z_T, z_L) [m]

    @property
    def symbolic(self) -> bool:
        return self.mass_inverse is not None


@lru_cache(maxsize=64)
def coefficients(params: VehicleParams) -> Coefficients:
    """`params`' numbers as the equations use them."""
    return Coefficients(
        mass_kg=params.rigid_body.mass_kg,
        cg_m=params.rigid_body.cg_m,
        inertia_origin=inertia_about_origin(params),
        added_mass=params.added_mass_matrix_array,
        linear_damping=params.linear_damping_matrix_array,
        quadratic_damping=params.quadratic_damping.vector(),
        mass_matrix=mass_matrix(params),
        mass_inverse=None,
        net_weight_N=-params.hydrostatics.net_buoyancy_N,
        arms=params.restoring_arms(),
        buoyancy_centre=buoyancy_centre(params),
    )


def _as_coefficients(params: VehicleParams | Coefficients) -> Coefficients:
    return params if isinstance(params, Coefficients) else coefficients(params)


def _entries(params: VehicleParams) -> list[tuple[str, np.ndarray]]:
    """theta's groups in order, each as the numeric matrix `params` gives it."""
    c = coefficients(params)
    column = lambda values: np.reshape(np.asarray(values, dtype=float), (-1, 1))  # noqa: E731
    return [
        ("mass_kg", column([c.mass_kg])),
        ("cg_m", column(c.cg_m)),
        ("inertia_origin", c.inertia_origin),
        ("added_mass", c.added_mass),
        ("linear_damping", c.linear_damping),
        ("quadratic_damping", column(c.quadratic_damping)),
        ("mass_inverse", np.linalg.inv(c.mass_matrix)),
        ("net_weight_N", column([c.net_weight_N])),
        ("arms", column(c.arms)),
        ("buoyancy_centre", column(c.buoyancy_centre)),
    ]


#: theta's groups stated in full whatever their zeros (a draw of the net buoyancy makes a
#: neutral vehicle's W - B non-zero); every other group keeps the structure's zeros (the
#: errors scale its entries, so a vehicle of the same structure has zeros there too).
_DENSE = ("mass_kg", "net_weight_N")


def _pattern(matrix: np.ndarray) -> ca.Sparsity:
    return ca.sparsify(ca.DM(matrix)).sparsity()


def _inverse_pattern(mass: np.ndarray) -> ca.Sparsity:
    """Where M^-1 may be non-zero for an M with the zeros of `mass`: within each block of
    DOFs that M couples (the connected components of its pattern)."""
    _, block = connected_components(csr_matrix(mass != 0), directed=False)
    return _pattern((block[:, None] == block[None, :]).astype(float))


def _sparsity(name: str, matrix: np.ndarray, structure: VehicleParams) -> ca.Sparsity:
    if name in _DENSE:
        return ca.Sparsity.dense(*matrix.shape)
    if name == "mass_inverse":
        return _inverse_pattern(mass_matrix(structure))
    return _pattern(matrix)


def symbolic_coefficients(structure: VehicleParams) -> tuple[Coefficients, ca.SX]:
    """Coefficients as SX symbols, and theta, the vector of them all: each group with the
    zeros of `structure`'s (`_DENSE` aside), so the graph holds no more terms than the
    structure's own (`coefficient_values` packs a vehicle's numbers)."""
    parts, symbols = {}, []
    for name, matrix in _entries(structure):
        sparsity = _sparsity(name, matrix, structure)
        nonzeros = ca.SX.sym(name, sparsity.nnz())
        parts[name] = ca.SX(sparsity, nonzeros)
        symbols.append(nonzeros)

    def split(name: str) -> tuple:
        return tuple(parts[name][i] for i in range(parts[name].numel()))

    c = Coefficients(
        mass_kg=parts["mass_kg"],
        cg_m=parts["cg_m"],
        inertia_origin=parts["inertia_origin"],
        added_mass=parts["added_mass"],
        linear_damping=parts["linear_damping"],
        quadratic_damping=parts["quadratic_damping"],
        mass_matrix=None,
        mass_inverse=parts["mass_inverse"],
        net_weight_N=parts["net_weight_N"],
        arms=split("arms"),
        buoyancy_centre=split("buoyancy_centre"),
    )
    return c, ca.vertcat(*symbols)


def coefficient_values(structure: VehicleParams, params: VehicleParams) -> np.ndarray:
    """theta of `symbolic_coefficients(structure)` holding `params`' numbers. Raises
    ValueError naming the group when `params` has a non-zero where `structure` has a zero
    (another structure: it needs its own Function); M^-1 needs M's zeros only."""
    values = []
    for (name, pattern), (_, matrix) in zip(_entries(structure), _entries(params), strict=True):
        sparsity = _sparsity(name, pattern, structure)
        kept = ca.project(ca.DM(matrix), sparsity)
        if name == "mass_inverse":  # zero outside the blocks wherever M's zeros hold
            mass, own = mass_matrix(structure), mass_matrix(params)
            exact = not np.any((own != 0) & (mass == 0))
        else:
            exact = np.array_equal(np.array(ca.densify(kept)), matrix)
        if not exact:
            raise ValueError(f"{name}: non-zero entries where the structure has zeros")
        values.append(np.array(kept.nonzeros(), dtype=float))
    return np.concatenate(values)


def _constant(matrix):
    """A numeric matrix with its zeros structural, so the graph holds no 0 * x terms (a
    symbolic one as it is)."""
    return matrix if isinstance(matrix, ca.SX) else ca.sparsify(ca.DM(matrix))


def _present(value) -> bool:
    """Whether a coefficient enters the graph: a symbol, or a non-zero number."""
    return not value.is_zero() if isinstance(value, ca.SX) else bool(value)


def _any(vector) -> bool:
    """Whether a vector has an entry that enters the graph (symbols: a structural one)."""
    return vector.nnz() > 0 if isinstance(vector, ca.SX) else any(vector)


def _skew_of(vector):
    return skew(vector) if isinstance(vector, ca.SX) else ca.DM(_skew_np(vector))


def coriolis_matrix(params: VehicleParams | Coefficients, nu):
    """C(nu) = C_RB(nu) + C_A(nu) (Fossen eqs. 3.60 and 6.43); skew-symmetric."""
    c = _as_coefficients(params)
    m = c.mass_kg
    nu1, nu2 = nu[0:3], nu[3:6]
    added = c.added_mass
    a = ca.mtimes(_constant(added[:3, :3]), nu1) + ca.mtimes(_constant(added[:3, 3:]), nu2)
    b = ca.mtimes(_constant(added[3:, :3]), nu1) + ca.mtimes(_constant(added[3:, 3:]), nu2)
    c_rb = ca.diagcat(m * skew(nu2), -skew(ca.mtimes(c.inertia_origin, nu2)))
    if _any(c.cg_m):
        s_g = _skew_of(c.cg_m)
        c_rb += ca.vertcat(
            ca.horzcat(ca.DM.zeros(3, 3), -m * ca.mtimes(skew(nu2), s_g)),
            ca.horzcat(m * ca.mtimes(s_g, skew(nu2)), ca.DM.zeros(3, 3)),
        )
    c_a = ca.vertcat(
        ca.horzcat(ca.DM.zeros(3, 3), -skew(a)),
        ca.horzcat(-skew(a), -skew(b)),
    )
    return c_rb + c_a


def damping_matrix(params: VehicleParams | Coefficients, nu):
    """D(nu) = D_L + diag(-quadratic * |nu|) (positive-definite for nu != 0)."""
    c = _as_coefficients(params)
    quad = c.quadratic_damping
    return _constant(c.linear_damping) + ca.diag(-quad * ca.fabs(nu))


def sinc(a):
    """sin(a)/a, smooth through a = 0 (series below |a| < 1e-4, exact to rounding)."""
    return ca.if_else(ca.fabs(a) < 1e-4, 1 - a**2 / 6, ca.sin(a) / a)


def _restoring_factored(
    params: VehicleParams | Coefficients, eta, eta_p, nu, nu_p, variant: Restoring
):
    """g(eta) of Fossen eq. 4.6, with a = W r_g - B r_b and h = a_z (`restoring_arms`):
    g = [(W-B) s_th, -(W-B) c_th s_phi, -(W-B) c_th c_phi,
         h_T c_th s_phi - a_y c_th c_phi, h_L s_th + a_x c_th c_phi,
         -a_x c_th s_phi - a_y s_th],
    factored at the scheduling pose eta_p as `variant` says (terms with a zero arm are
    left out of the graph)."""
    if variant is Restoring.NONE:
        return ca.DM.zeros(6, 1)
    c = _as_coefficients(params)
    w_minus_b = c.net_weight_N
    a_x, a_y, h_t, h_l = c.arms
    phi_p, th_p = eta_p[3], eta_p[4]
    exact = variant is Restoring.PAPER  # sin at p, scaled by u / u_p below

    def s_phi(coef):
        return coef * ca.sin(phi_p) if exact else coef * sinc(phi_p) * eta[3]

    def s_th(coef):
        return coef * ca.sin(th_p) if exact else coef * sinc(th_p) * eta[4]

    c_phi, c_th = ca.cos(phi_p), ca.cos(th_p)
    k, m, n = s_phi(h_t * c_th), s_th(h_l), 0
    if _present(a_x):
        m, n = m + a_x * c_th * c_phi, n + s_phi(-a_x * c_th)
    if _present(a_y):
        k, n = k - a_y * c_th * c_phi, n + s_th(-a_y)
    g = ca.vertcat(s_th(w_minus_b), s_phi(-w_minus_b * c_th), -w_minus_b * c_th * c_phi, k, m, n)
    if variant is Restoring.PAPER:
        u_p = nu_p[0]
        sign = ca.if_else(u_p >= 0, 1, -1)
        u_guarded = sign * ca.fmax(ca.fabs(u_p), PAPER_U_GUARD)
        return g * (nu[0] / u_guarded)
    return g


def factored_rhs(
    params: VehicleParams | Coefficients,
    x,
    tau,
    p,
    current_ned=None,
    restoring: Restoring = Restoring.SINC,
):
    """x_dot of the 6-DOF model with every coefficient scheduled at p (affine in x, tau).

    x, p: 12-vectors [nu; eta]; tau: 6-vector [N, N m] of generalised forces;
    current_ned: 3-vector current velocity in NED [m/s] (None = still water); params: the
    vehicle or its `Coefficients` (numbers or symbols).
    """
    c = _as_coefficients(params)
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
        - ca.mtimes(coriolis_matrix(c, nu_rp), nu_r)
        - ca.mtimes(damping_matrix(c, nu_rp), nu_r)
        - _restoring_factored(c, eta, eta_p, nu, nu_p, restoring)
    )
    if c.symbolic:
        nu_r_dot = ca.mtimes(c.mass_inverse, forces)
    else:
        nu_r_dot = ca.solve(ca.DM(c.mass_matrix), forces)
    nu_c_dot = ca.vertcat(ca.mtimes(skew(current_body), nu[3:6]), ca.DM.zeros(3, 1))
    eta_dot = ca.mtimes(kinematics_matrix(eta_p), nu)
    return ca.vertcat(nu_r_dot + nu_c_dot, eta_dot)


def vehicle_rhs(params: VehicleParams | Coefficients, x, tau, current_ned=None):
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
