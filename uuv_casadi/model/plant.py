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
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from uuv_casadi.model.dynamics import vehicle_rhs
from uuv_casadi.model.layout import (
    ETA_NAMES,
    RIGID_BODY,
    StateLayout,
    plant_layout,
    rpm_names,
)
from uuv_casadi.model.params import RpmLag, VehicleParams
from uuv_casadi.model.thrusters import (
    allocation_matrix,
    control_layout,
    lag_rhs,
    lag_state_space,
    rpm_to_thrust,
    saturate,
    thrust_rate,
    thrust_to_rpm,
)


@dataclass(frozen=True)
class PlantModel:
    """CasADi Functions of the plant; build once with `build_plant`."""

    rhs: ca.Function  # (x[24], T_cmd[n], current[3][, fault[2n+1]]) -> x_dot[24]
    thrust: ca.Function  # (x[24]) -> thrust per thruster its rpm gives [N] (x share: delivered)
    forces: ca.Function  # (x[24]) -> controlled [tau; tau_dot] from rpm feedback
    n_thrusters: int
    layout: StateLayout
    fault_size: int = 0  # the rhs's fault input (0: none; 2n + 1 with `faults=True`)

    @property
    def n_states(self) -> int:
        return self.layout.size


def build_plant(
    params: VehicleParams,
    software: VehicleParams | None = None,
    dead_band_N: tuple[float, ...] | None = None,
    faults: bool = False,
) -> PlantModel:
    """Build the plant's right-hand side as one SX Function.

    `software` is the vehicle the onboard software believes in (default: `params`, the
    truth): its limits and thrust map turn the command into rpm and the rpm feedback into
    forces, while the water answers the rpm with `params`' map and allocation. A command
    within a unit's `dead_band_N` [N] turns no propeller. `faults` adds the fault input
    (module docstring); without it the Function is the nominal one, unchanged."""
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
    rpm_cmd = thrust_to_rpm(soft, saturate(t_cmd, ca.DM(soft.lower_N), ca.DM(soft.upper_N)))
    if dead_band_N is not None:
        rpm_cmd = ca.if_else(ca.fabs(t_cmd) <= ca.DM(dead_band_N), 0, rpm_cmd)
    fault = ca.SX.sym("fault", 2 * n + 1) if faults else None
    if fault is not None:
        rpm_cmd = fault[n : 2 * n] * rpm_cmd
    rpm_rate, rpm_ddot = _lag_rhs(thr.lags, rpm, rpm_dot, rpm_cmd)
    thrust = rpm_to_thrust(thr, rpm)
    if fault is None:
        tau = ca.mtimes(ca.DM(allocation_matrix(thr)), thrust)
    else:
        tau = ca.mtimes(ca.DM(allocation_matrix(thr)), fault[:n] * thrust)
        tau = tau - buoyancy_change_force(params, x[RIGID_BODY.span(ETA_NAMES)], fault[2 * n])
    x_dot = ca.vertcat(vehicle_rhs(params, x[rigid], tau, current), rpm_rate, rpm_ddot)
    own = params if software is None else software
    controlled = ca.DM(allocation_matrix(soft)[list(control_layout(own).controlled), :])
    measured = thrust if software is None else rpm_to_thrust(soft, rpm)
    thrust_dot = thrust_rate(soft, rpm, rpm_dot)
    forces = ca.vertcat(ca.mtimes(controlled, measured), ca.mtimes(controlled, thrust_dot))
    inputs, names = [x, t_cmd, current], ["x", "T_cmd", "current"]
    if fault is not None:
        inputs, names = [*inputs, fault], [*names, "fault"]
    return PlantModel(
        rhs=ca.Function("plant_rhs", inputs, [x_dot], names, ["x_dot"]),
        thrust=ca.Function("plant_thrust", [x], [thrust], ["x"], ["thrust"]),
        forces=ca.Function("plant_forces", [x], [forces], ["x"], ["tau_and_rate"]),
        n_thrusters=n,
        layout=layout,
        fault_size=0 if fault is None else 2 * n + 1,
    )


def buoyancy_change_force(params: VehicleParams, eta, d_b):
    """The restoring force's change [N, N m] when the buoyancy B grows by d_b [N] at the
    CB (Fossen eq. 4.6 with W - B -> -d_b and a = W r_g - B r_b -> -d_b r_b; with the
    metacentric shorthand r_b = r_g - GM e_z, GM_T for roll and GM_L for pitch)."""
    hs, r_g = params.hydrostatics, params.rigid_body.cg_m
    if hs.cb_m is not None:
        x_b, y_b, z_t, z_l = hs.cb_m[0], hs.cb_m[1], hs.cb_m[2], hs.cb_m[2]
    else:
        x_b, y_b = r_g[0], r_g[1]
        z_t, z_l = r_g[2] - hs.gm_transverse_m, r_g[2] - hs.gm_longitudinal_m
    a_x, a_y, h_t, h_l = -d_b * x_b, -d_b * y_b, -d_b * z_t, -d_b * z_l
    s_phi, c_phi, s_th, c_th = ca.sin(eta[3]), ca.cos(eta[3]), ca.sin(eta[4]), ca.cos(eta[4])
    return ca.vertcat(
        -d_b * s_th, d_b * c_th * s_phi, d_b * c_th * c_phi,
        h_t * c_th * s_phi - a_y * c_th * c_phi,
        h_l * s_th + a_x * c_th * c_phi,
        -a_x * c_th * s_phi - a_y * s_th,
    )  # fmt: skip


def _lag_rhs(lags: tuple[RpmLag, ...], rpm, rpm_dot, rpm_cmd) -> tuple:
    """(rpm', rpm_dot') of every unit's lag (`thrusters.lag_state_space`), elementwise."""
    if all(lag.order == 2 for lag in lags):
        mats = [lag_state_space(lag) for lag in lags]
        a10 = ca.DM([a[1, 0] for a, _, _ in mats])
        a11 = ca.DM([a[1, 1] for a, _, _ in mats])
        b10 = ca.DM([b[1, 0] for _, b, _ in mats])
        return rpm_dot, a10 * rpm + a11 * rpm_dot + b10 * rpm_cmd
    rows = [lag_rhs(lag, rpm[i], rpm_dot[i], rpm_cmd[i]) for i, lag in enumerate(lags)]
    return ca.vertcat(*(r[0] for r in rows)), ca.vertcat(*(r[1] for r in rows))
