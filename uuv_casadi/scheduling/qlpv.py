"""The controller's prediction model and its quasi-LPV form x_dot = A(p) x + B(p) U + a(p).

Controller state: the vehicle's `ControlLayout.state` (for the paper's vehicle docs/paper.md §2's
chi = [u, v, w, q, r, x, y, z, theta, psi]) and, with the lag, the lagged commanded
generalised forces and their rates (a first-order lag leaves the rates' states unused at 0:
`model.thrusters.lag_state_space`). Input U: the commanded generalised forces of the
controlled DOFs (the paper's [tau_u, tau_v, tau_w, tau_q, tau_r]).

A(p), B(p) and a(p) come by *function substitution*: the model is written once in
factored form (`uuv_casadi.model.dynamics.factored_rhs`), affine in the state for a
fixed scheduling parameter p, so A = d f/d x, B = d f/d U and a = f(0, 0, p) are exact:
A(p) p + B(p) U + a(p) = f(p, U). The restoring-term factorisation is selected by
`Restoring` (the paper's divide-by-u variant or the singularity-free sinc one).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from uuv_casadi.model.dynamics import Restoring, reduced_factored_rhs
from uuv_casadi.model.layout import ControlLayout, StateLayout
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import control_layout, lag_rhs


@dataclass(frozen=True)
class ControllerModel:
    """Symbolic controller model and its QLPV matrices, as CasADi Functions of p."""

    f: ca.Function  # (x, U, current) -> x_dot, nonlinear
    a_matrix: ca.Function  # (p, current) -> A(p)
    b_matrix: ca.Function  # (p) -> B(p)
    affine: ca.Function  # (p, current) -> a(p)
    layout: StateLayout
    with_lag: bool
    restoring: Restoring
    control: ControlLayout

    @property
    def n_states(self) -> int:
        return self.layout.size

    @property
    def n_inputs(self) -> int:
        return self.control.n_inputs

    @property
    def n_outputs(self) -> int:
        """Rows of y (the tracked pose: `ControlLayout.outputs`)."""
        return self.control.n_outputs

    @property
    def output_index(self) -> np.ndarray:
        """Where each output sits in the state."""
        return self.layout.index(self.control.outputs.names)

    @property
    def output_matrix(self) -> np.ndarray:
        """C with y = C x (the position and the predicted angles)."""
        c = np.zeros((self.n_outputs, self.n_states))
        c[range(self.n_outputs), self.output_index] = 1.0
        return c


def build_controller_model(
    params: VehicleParams,
    restoring: Restoring = Restoring.SINC,
    with_lag: bool = True,
) -> ControllerModel:
    """Build the controller's model (optionally with the lag on tau) and its QLPV form.

    The current (NED, m/s) is a parameter of A and a: the hydrodynamic terms act on the
    velocity relative to the water (Munk moment, damping), which the incremental (delta)
    formulation alone only sees as a disturbance that is constant over a step. Pass zeros
    for the paper's still-water model.
    """
    control = control_layout(params)
    layout = control.controller(with_lag)
    n, m = layout.size, control.n_inputs
    x = ca.SX.sym("x", n)
    p = ca.SX.sym("p", n)
    u_cmd = ca.SX.sym("U", m)
    current = ca.SX.sym("current", 3)
    if with_lag:
        body_span = layout.span(control.state.names)
        lag_names = control.lag_names
        tau, tau_dot = x[layout.span(lag_names[:m])], x[layout.span(lag_names[m:])]
        tau_rate, tau_ddot = lag_rhs(params.thrusters.lag, tau, tau_dot, u_cmd)
        body = reduced_factored_rhs(
            params, control, x[body_span], tau, p[body_span], current, restoring
        )
        factored = ca.vertcat(body, tau_rate, tau_ddot)
    else:
        factored = reduced_factored_rhs(params, control, x, u_cmd, p, current, restoring)
    a_sym = ca.jacobian(factored, x)
    b_sym = ca.jacobian(factored, u_cmd)
    aff_sym = ca.substitute(factored, ca.vertcat(x, u_cmd), ca.DM.zeros(n + m, 1))
    assert not ca.depends_on(a_sym, x) and not ca.depends_on(b_sym, ca.vertcat(x, u_cmd))
    nonlinear = ca.substitute(factored, p, x)
    return ControllerModel(
        f=ca.Function(
            "controller_f", [x, u_cmd, current], [nonlinear], ["x", "U", "current"], ["x_dot"]
        ),
        a_matrix=ca.Function("qlpv_A", [p, current], [a_sym], ["p", "current"], ["A"]),
        b_matrix=ca.Function("qlpv_B", [p], [b_sym], ["p"], ["B"]),
        affine=ca.Function("qlpv_a", [p, current], [aff_sym], ["p", "current"], ["a"]),
        layout=layout,
        with_lag=with_lag,
        restoring=restoring,
        control=control,
    )
