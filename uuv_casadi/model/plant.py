"""The simulation plant: 6-DOF vehicle + per-thruster saturation, rpm lag and thrust map.

State (`model.layout.plant_layout`): [nu (6); eta (6); rpm (n_thr); rpm_dot (n_thr)] (a
unit with a first-order lag leaves its rpm_dot unused at 0: `thrusters.lag_state_space`);
input: commanded thrust per thruster T_cmd [N]; parameter: NED current [m/s]. The command
is saturated at each thruster's limits, mapped to a commanded rpm, lagged by its G(s),
mapped back to thrust and allocated: tau = B T (`uuv_casadi.model.thrusters`).

A plant built with `faults=True` (only a scenario with a ``faults:`` timeline flies one;
`simulation.faults`) takes a fourth input, fault = [share (n); gate (n); dB]: unit i
delivers share_i x the thrust its rpm gives (a degraded propeller), its commanded rpm is
gate_i x the command's (0: the motor is not driven), and the buoyancy B changes by dB [N]
at the CB (a payload dropped or a compartment flooded, the mass unchanged).

A *parametric* plant (`parametric_plant`, `build_plant(parametric=True)`) takes the truth's
numbers as an input theta after the current: the rigid body, M_A, D_L, the quadratic
derivatives, M^-1, W - B, the restoring arms and the CB (`dynamics.symbolic_coefficients`),
then per thruster the true forward and reverse thrust coefficients, its lag's state-space
entries and its dead band [N] (`truth_parameters` packs them from a `VehicleParams`). The
software side (limits, nominal thrust map, allocation) is the structure's. One Function,
hence one compiled integrator, serves every vehicle that differs from the structure by
numbers only (`ParametricStructureError` otherwise); `with_truth` binds one theta.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from uuv_casadi.model.dynamics import (
    Coefficients,
    coefficient_values,
    coefficients,
    symbolic_coefficients,
    vehicle_rhs,
)
from uuv_casadi.model.layout import (
    ETA_NAMES,
    RIGID_BODY,
    StateLayout,
    plant_layout,
    rpm_names,
)
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import (
    allocation_matrix,
    control_layout,
    lag_state_space,
    lags_rhs,
    rpm_to_thrust,
    saturate,
    thrust_rate,
    thrust_to_rpm,
)


@dataclass(frozen=True)
class PlantModel:
    """CasADi Functions of the plant; build once with `build_plant`."""

    rhs: ca.Function  # (x[24], T_cmd[n], current[3][, theta][, fault[2n+1]]) -> x_dot[24]
    thrust: ca.Function  # (x[24][, theta]) -> thrust per thruster its rpm gives [N] (x share)
    forces: ca.Function  # (x[24]) -> controlled [tau; tau_dot] from rpm feedback
    n_thrusters: int
    layout: StateLayout
    fault_size: int = 0  # the rhs's fault input (0: none; 2n + 1 with `faults=True`)
    theta_size: int = 0  # the parametric rhs's truth input (0: the numbers are constants)
    #: Bound by `with_truth`: theta, and the parametric rhs (x, T_cmd, current, theta[,
    #: fault]) that `rhs` and `thrust` (then without theta) call with it.
    theta: np.ndarray | None = None
    parametric_rhs: ca.Function | None = None

    @property
    def n_states(self) -> int:
        return self.layout.size


def build_plant(
    params: VehicleParams,
    software: VehicleParams | None = None,
    dead_band_N: tuple[float, ...] | None = None,
    faults: bool = False,
    parametric: bool = False,
) -> PlantModel:
    """Build the plant's right-hand side as one SX Function.

    `software` is the vehicle the onboard software believes in (default: `params`, the
    truth): its limits and thrust map turn the command into rpm and the rpm feedback into
    forces, while the water answers the rpm with `params`' map and allocation. A command
    within a unit's `dead_band_N` [N] turns no propeller. `faults` adds the fault input
    (module docstring); without it the Function is the nominal one, unchanged.
    `parametric`: `params` is the structure and the software; the truth's numbers are the
    input theta (module docstring; `dead_band_N` and `software` must then be None)."""
    thr = params.thrusters
    soft = thr if software is None else software.thrusters
    n = len(thr.units)
    layout = plant_layout(n)
    x = ca.SX.sym("x", layout.size)
    t_cmd = ca.SX.sym("T_cmd", n)
    current = ca.SX.sym("current", 3)
    rigid = slice(0, RIGID_BODY.size)
    rpm_keys, rate_keys = rpm_names(n)
    rpm, rpm_dot = x[layout.span(rpm_keys)], x[layout.span(rate_keys)]
    truth = _TruthSymbols.of(params) if parametric else None
    assert truth is None or (software is None and dead_band_N is None)
    rpm_cmd = thrust_to_rpm(soft, saturate(t_cmd, ca.DM(soft.lower_N), ca.DM(soft.upper_N)))
    band = ca.DM(dead_band_N) if dead_band_N is not None else None
    band = truth.dead_band if truth is not None else band
    if band is not None:
        rpm_cmd = ca.if_else(ca.fabs(t_cmd) <= band, 0, rpm_cmd)
    fault = ca.SX.sym("fault", 2 * n + 1) if faults else None
    if fault is not None:
        rpm_cmd = fault[n : 2 * n] * rpm_cmd
    if truth is None:
        rpm_rate, rpm_ddot = lags_rhs(thr.lags, rpm, rpm_dot, rpm_cmd)
        thrust = rpm_to_thrust(thr, rpm)
    else:
        rpm_rate, rpm_ddot = _lag_entries_rhs(truth.lag, rpm, rpm_dot, rpm_cmd)
        thrust = rpm_to_thrust(truth.thrust_map, rpm)
    body = params if truth is None else truth.body
    if fault is None:
        tau = ca.mtimes(ca.DM(allocation_matrix(thr)), thrust)
    else:
        tau = ca.mtimes(ca.DM(allocation_matrix(thr)), fault[:n] * thrust)
        tau = tau - buoyancy_change_force(body, x[RIGID_BODY.span(ETA_NAMES)], fault[2 * n])
    x_dot = ca.vertcat(vehicle_rhs(body, x[rigid], tau, current), rpm_rate, rpm_ddot)
    own = params if software is None else software
    controlled = ca.DM(allocation_matrix(soft)[list(control_layout(own).controlled), :])
    measured = thrust if software is None and truth is None else rpm_to_thrust(soft, rpm)
    thrust_dot = thrust_rate(soft, rpm, rpm_dot)
    forces = ca.vertcat(ca.mtimes(controlled, measured), ca.mtimes(controlled, thrust_dot))
    inputs, names = [x, t_cmd, current], ["x", "T_cmd", "current"]
    thrust_in, thrust_names = [x], ["x"]
    if truth is not None:
        inputs, names = [*inputs, truth.theta], [*names, "theta"]
        thrust_in, thrust_names = [x, truth.theta], ["x", "theta"]
    if fault is not None:
        inputs, names = [*inputs, fault], [*names, "fault"]
    return PlantModel(
        rhs=ca.Function("plant_rhs", inputs, [x_dot], names, ["x_dot"]),
        thrust=ca.Function("plant_thrust", thrust_in, [thrust], thrust_names, ["thrust"]),
        forces=ca.Function("plant_forces", [x], [forces], ["x"], ["tau_and_rate"]),
        n_thrusters=n,
        layout=layout,
        fault_size=0 if fault is None else 2 * n + 1,
        theta_size=0 if truth is None else truth.theta.numel(),
    )


class ParametricStructureError(ValueError):
    """A truth that differs from the parametric plant's structure by more than numbers."""


@dataclass(frozen=True)
class _ThrustMap:
    """The true thrust map's coefficients as `thrusters.rpm_to_thrust` reads them."""

    forward_coefficients: Any
    reverse_coefficients: Any
    symmetric: bool = False


@dataclass(frozen=True)
class _TruthSymbols:
    """theta and the symbols it holds: the body's `Coefficients`, the thrust map, the lag
    entries (`_lag_entries`, n x 6 with the structure's zeros) and the dead bands [N]."""

    body: Coefficients
    thrust_map: _ThrustMap
    lag: ca.SX
    dead_band: ca.SX
    theta: ca.SX

    @classmethod
    def of(cls, structure: VehicleParams) -> _TruthSymbols:
        body, body_theta = symbolic_coefficients(structure)
        n = len(structure.thrusters.units)
        forward, reverse = ca.SX.sym("K_forward", n), ca.SX.sym("K_reverse", n)
        sparsity = _lag_sparsity(structure)
        lag_nz = ca.SX.sym("lag", sparsity.nnz())
        band = ca.SX.sym("dead_band_N", n)
        theta = ca.vertcat(body_theta, forward, reverse, lag_nz, band)
        thrust_map = _ThrustMap(forward, reverse)
        return cls(body, thrust_map, ca.SX(sparsity, lag_nz), band, theta)


def _lag_entries(thrusters) -> np.ndarray:
    """Per unit (rows) its lag's [A00, A01, A10, A11, B0, B1] (`lag_state_space`)."""
    rows = []
    for lag in thrusters.lags:
        a, b, _ = lag_state_space(lag)
        rows.append([a[0, 0], a[0, 1], a[1, 0], a[1, 1], b[0, 0], b[1, 0]])
    return np.array(rows, dtype=float)


def _lag_sparsity(structure: VehicleParams) -> ca.Sparsity:
    return ca.sparsify(ca.DM(_lag_entries(structure.thrusters))).sparsity()


def _lag_entries_rhs(entries, rpm, rpm_dot, rpm_cmd) -> tuple:
    """(rpm', rpm_dot') of every unit's lag from its state-space entries, elementwise."""
    col = [entries[:, k] for k in range(6)]
    return (
        col[0] * rpm + col[1] * rpm_dot + col[4] * rpm_cmd,
        col[2] * rpm + col[3] * rpm_dot + col[5] * rpm_cmd,
    )


def truth_parameters(
    structure: VehicleParams, truth: VehicleParams, dead_band_N: tuple[float, ...] | None = None
) -> np.ndarray:
    """theta of `parametric_plant(structure)` for the flown `truth` and its dead bands [N].
    Raises `ParametricStructureError` for a truth of another structure (thruster count or
    geometry, lag order, M_A or D_L non-zero where the structure's are zero)."""
    thr, own = structure.thrusters, truth.thrusters
    if len(own.units) != len(thr.units) or not np.array_equal(
        allocation_matrix(own), allocation_matrix(thr)
    ):
        raise ParametricStructureError("the thrusters differ in number or geometry")
    try:
        body = coefficient_values(structure, truth)
    except ValueError as exc:
        raise ParametricStructureError(str(exc)) from None
    lag = ca.project(ca.DM(_lag_entries(own)), _lag_sparsity(structure))
    if not np.array_equal(np.array(ca.densify(lag)), _lag_entries(own)):
        raise ParametricStructureError("a thruster's lag is of another order")
    band = np.zeros(len(thr.units)) if dead_band_N is None else np.asarray(dead_band_N, float)
    parts = [body, own.forward_coefficients, own.reverse_coefficients, lag.nonzeros(), band]
    return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])


@lru_cache(maxsize=16)
def parametric_plant(structure: VehicleParams, faults: bool = False) -> PlantModel:
    """`build_plant(structure, faults=faults, parametric=True)`, built once per process."""
    return build_plant(structure, faults=faults, parametric=True)


def with_truth(plant: PlantModel, theta: np.ndarray) -> PlantModel:
    """A parametric plant with its truth bound: `rhs` (x, T_cmd, current[, fault]) and
    `thrust` (x) as a plant's, and `theta` and `parametric_rhs` for the integrator."""
    if plant.theta_size == 0 or len(theta) != plant.theta_size:
        raise ValueError(f"expected a parametric plant and {plant.theta_size} truth numbers")
    theta = np.asarray(theta, dtype=float)
    return dataclasses.replace(
        plant,
        rhs=_bound(plant.rhs, 3, theta),
        thrust=_bound(plant.thrust, 1, theta),
        theta=theta,
        parametric_rhs=plant.rhs,
    )


def _bound(function: ca.Function, position: int, theta: np.ndarray) -> ca.Function:
    """`function` with its input `position` fixed at theta."""
    kept = [i for i in range(function.n_in()) if i != position]
    args = [ca.MX.sym(function.name_in(i), function.sparsity_in(i)) for i in kept]
    full = [*args[:position], ca.DM(theta), *args[position:]]
    names = [function.name_in(i) for i in kept]
    return ca.Function(function.name(), args, function.call(full), names, function.name_out())


def buoyancy_change_force(params: VehicleParams | Coefficients, eta, d_b):
    """The restoring force's change [N, N m] when the buoyancy B grows by d_b [N] at the
    CB (Fossen eq. 4.6 with W - B -> -d_b and a = W r_g - B r_b -> -d_b r_b;
    `dynamics.buoyancy_centre`)."""
    body = params if isinstance(params, Coefficients) else coefficients(params)
    x_b, y_b, z_t, z_l = body.buoyancy_centre
    a_x, a_y, h_t, h_l = -d_b * x_b, -d_b * y_b, -d_b * z_t, -d_b * z_l
    s_phi, c_phi, s_th, c_th = ca.sin(eta[3]), ca.cos(eta[3]), ca.sin(eta[4]), ca.cos(eta[4])
    return ca.vertcat(
        -d_b * s_th, d_b * c_th * s_phi, d_b * c_th * c_phi,
        h_t * c_th * s_phi - a_y * c_th * c_phi,
        h_l * s_th + a_x * c_th * c_phi,
        -a_x * c_th * s_phi - a_y * s_th,
    )  # fmt: skip
