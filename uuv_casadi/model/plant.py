"""The simulation plant: 6-DOF vehicle + per-thruster saturation, rpm lag and thrust map.

State (24, `model.layout.plant_layout`): [nu (6); eta (6); rpm (n_thr); rpm_dot (n_thr)];
input: commanded thrust per thruster T_cmd [N]; parameter: NED current [m/s]. The command
is saturated at max_thrust_N, mapped to a commanded rpm, lagged by G(s), mapped back to
thrust and allocated: tau = B T (`uuv_casadi.model.thrusters`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from uuv_casadi.model.dynamics import vehicle_rhs
from uuv_casadi.model.layout import (
    CONTROLLED_DOFS,
    RIGID_BODY,
    StateLayout,
    plant_layout,
    rpm_names,
)
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import (
    allocation_matrix,
    lag_state_space,
    rpm_to_thrust,
    saturate,
    thrust_to_rpm,
)


@dataclass(frozen=True)
class PlantModel:
    """CasADi Functions of the plant; build once with `build_plant`."""

    rhs: ca.Function  # (x[24], T_cmd[n], current[3]) -> x_dot[24]
    thrust: ca.Function  # (x[24]) -> actual thrust per thruster [N]
    forces: ca.Function  # (x[24]) -> controlled [tau (5); tau_dot (5)] from rpm feedback
    n_thrusters: int
    layout: StateLayout

    @property
    def n_states(self) -> int:
        return self.layout.size


def build_plant(params: VehicleParams) -> PlantModel:
    """Build the plant's right-hand side as one SX Function."""
    thr = params.thrusters
    n = len(thr.units)
    layout = plant_layout(n)
    x = ca.SX.sym("x", layout.size)
    t_cmd = ca.SX.sym("T_cmd", n)
    current = ca.SX.sym("current", 3)
    rigid = slice(0, RIGID_BODY.size)
    rpm_keys, rate_keys = rpm_names(n)
    rpm, rpm_dot = x[layout.span(rpm_keys)], x[layout.span(rate_keys)]
    a_lag, b_lag, _ = lag_state_space(thr.lag)
    rpm_cmd = thrust_to_rpm(thr, saturate(t_cmd, thr.max_thrust_N))
    rpm_ddot = a_lag[1, 0] * rpm + a_lag[1, 1] * rpm_dot + b_lag[1, 0] * rpm_cmd
    thrust = rpm_to_thrust(thr, rpm)
    tau = ca.mtimes(ca.DM(allocation_matrix(thr)), thrust)
    x_dot = ca.vertcat(vehicle_rhs(params, x[rigid], tau, current), rpm_dot, rpm_ddot)
    controlled = ca.DM(allocation_matrix(thr)[list(CONTROLLED_DOFS), :])
    thrust_dot = 2 * thr.thrust_coefficient * ca.fabs(rpm) * rpm_dot
    forces = ca.vertcat(ca.mtimes(controlled, thrust), ca.mtimes(controlled, thrust_dot))
    return PlantModel(
        rhs=ca.Function(
            "plant_rhs", [x, t_cmd, current], [x_dot], ["x", "T_cmd", "current"], ["x_dot"]
        ),
        thrust=ca.Function("plant_thrust", [x], [thrust], ["x"], ["thrust"]),
        forces=ca.Function("plant_forces", [x], [forces], ["x"], ["tau_and_rate"]),
        n_thrusters=n,
        layout=layout,
    )
