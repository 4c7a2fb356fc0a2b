"""Build the controllers a mission can fly, behind one interface.

Every controller offers `set_phase(name)`, `next_spec` (dt, horizon, hold of the next
step) and `step(x10, ref, depth_limit, psi_ms) -> ControlOutput`, so the mission loop does
not know which one it holds.
  pid       the paper's PID (controller/pid.py), on the first reference column
  mpc       traditional MPC: fixed 0.1 s ZOH step, no lag, no restoring-term treatment
  qlpv_mpc  the proposed per-phase QLPV-MPC, generated C by default
  nmpc      the same phases, cost and constraints on the nonlinear model, IPOPT (slow: a
            reference upper bound)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from uuv_casadi.codegen.compiled import compiled_solver
from uuv_casadi.controller.mpc import ControlOutput, MpcController
from uuv_casadi.controller.pid import PidController
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.errors import UserError
from uuv_casadi.formulation.phase import MpcConfig
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.scenario import CONTROLLERS, Scenario


@dataclass(frozen=True)
class StepSpec:
    dt: float
    horizon: int
    hold: Hold


class PidAdapter:
    """The PID behind the controller interface (one fixed period, no phases)."""

    def __init__(self, scenario: Scenario) -> None:
        self.pid = PidController(scenario.settings.controllers.pid)
        self.spec = StepSpec(scenario.settings.controllers.pid.dt, 1, Hold.ZOH)
        self.phase = "long"
        self.failures = 0

    @property
    def next_spec(self) -> StepSpec:
        return self.spec

    def set_phase(self, name: str) -> None:
        self.phase = name

    def step(
        self,
        x10: np.ndarray,
        ref: np.ndarray,
        depth_limit,
        psi_ms: float,
        lag_measured=None,
        current=None,
    ) -> ControlOutput:
        started = time.perf_counter()
        pose = np.array([x10[5], x10[6], x10[7], 0.0, x10[8], x10[9]])
        tau = self.pid.step(pose, ref[:, 0])
        solve_ms = (time.perf_counter() - started) * 1e3
        return ControlOutput(
            tau_start=tau, tau_end=tau, dt=self.spec.dt, hold=Hold.ZOH, phase=self.phase,
            ok=True, residual=0.0, slack=np.zeros(0), solve_ms=solve_ms, y_pred=ref[:, :1],
        )  # fmt: skip


def traditional_mpc_config(scenario: Scenario) -> MpcConfig:
    """controllers.mpc if given, else the proposed MPC's short phase for both phases with the
    traditional model (fixed step, no lag, restoring terms dropped)."""
    given = scenario.settings.controllers.mpc
    if given is not None:
        return given
    short = scenario.mpc.phases["short"]
    return MpcConfig(model="traditional", phases={"long": short, "short": short})


def build_controller(scenario: Scenario, name: str, backend: str | None = None):
    """The named controller for this scenario; backend 'c' or 'casadi' for the MPCs."""
    if name not in CONTROLLERS:
        raise UserError(f"unknown controller {name!r}; expected one of {', '.join(CONTROLLERS)}")
    if name == "pid":
        return PidAdapter(scenario)
    if name == "nmpc":
        mpc = scenario.mpc
        solvers = build_phase_solvers(scenario.vehicle, mpc, backend="nmpc")
        return MpcController(solvers, scenario.vehicle.thrusters.lag, "long")
    mpc = scenario.mpc if name == "qlpv_mpc" else traditional_mpc_config(scenario)
    backend = backend or scenario.settings.controllers.qlpv_backend
    solvers = build_phase_solvers(scenario.vehicle, mpc)
    if backend == "c":
        solvers = {p: compiled_solver(s) for p, s in solvers.items()}
    lag = scenario.vehicle.thrusters.lag if mpc.with_lag else None
    return MpcController(solvers, lag, "long")
