"""The simulation plant: 6-DOF vehicle + per-thruster saturation, rpm lag and thrust map.

State (`model.layout.plant_layout`): [nu (6); eta (6); rpm (n_thr); rpm_dot (n_thr)] (a
unit with a first-order lag leaves its rpm_dot unused at 0: `thrusters.lag_state_space`);
input: commanded thrust per thruster T_cmd [N]; parameter: NED current [m/s]. The command
is saturated at each thruster's limits, mapped to a commanded rpm, lagged by its G(s),
mapped back to thrust and allocated: tau = B T (`uuv_casadi.model.thrusters`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from uuv_casadi.model.dynamics import vehicle_rhs
from uuv_casadi.model.layout import RIGID_BODY, StateLayout, plant_layout, rpm_names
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

    rhs: ca.Function  # (x[24], T_cmd[n], current[3]) -> x_dot[24]
    thrust: ca.Function  # (x[24]) -> actual thrust per thruster [N]
    forces: ca.Function  # (x[24]) -> controlled [tau; tau_dot] from rpm feedback
    n_thrusters: int
    layout: StateLayout

    @property
    def n_states(self) -> int:
        return self.layout.size


def build_plant(
    params: VehicleParams,
    software: VehicleParams | None = None,
    dead_band_N: tuple[float, ...] | None = None,
) -> PlantModel:
    """Build the plant's right-hand side as one SX Function.

    `software` is the vehicle the onboard software believes in (default: `params`, the
    truth): its limits and thrust map turn the command into rpm and the rpm feedback into
    forces, while the water answers the rpm with `params`' map and allocation. A command
    within a unit's `dead_band_N` [N] turns no propeller."""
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
    rpm_rate, rpm_ddot = _lag_rhs(thr.lags, rpm, rpm_dot, rpm_cmd)
    thrust = rpm_to_thrust(thr, rpm)
    tau = ca.mtimes(ca.DM(allocation_matrix(thr)), thrust)
    x_dot = ca.vertcat(vehicle_rhs(params, x[rigid], tau, current), rpm_rate, rpm_ddot)
    own = params if software is None else software
    controlled = ca.DM(allocation_matrix(soft)[list(control_layout(own).controlled), :])
    measured = thrust if software is None else rpm_to_thrust(soft, rpm)
    thrust_dot = thrust_rate(soft, rpm, rpm_dot)
    forces = ca.vertcat(ca.mtimes(controlled, measured), ca.mtimes(controlled, thrust_dot))
    return PlantModel(
        rhs=ca.Function(
            "plant_rhs", [x, t_cmd, current], [x_dot], ["x", "T_cmd", "current"], ["x_dot"]
        ),
        thrust=ca.Function("plant_thrust", [x], [thrust], ["x"], ["thrust"]),
        forces=ca.Function("plant_forces", [x], [forces], ["x"], ["tau_and_rate"]),
        n_thrusters=n,
        layout=layout,
    )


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
