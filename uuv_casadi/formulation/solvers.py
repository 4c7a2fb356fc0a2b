"""Build the step Function of every phase of an `MpcConfig`, once."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from uuv_casadi.formulation.phase import MpcConfig, PhaseSpec
from uuv_casadi.formulation.qp import StepProblem, build_step_function
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import allocation_pinv
from uuv_casadi.scheduling.qlpv import ControllerModel, build_controller_model


@dataclass(frozen=True)
class PhaseSolver:
    """One phase's step Function (in-process CasADi, IPOPT reference, or compiled C)."""

    phase: str
    spec: PhaseSpec
    function: ca.Function
    problem: StepProblem
    backend: str

    @property
    def symbol(self) -> str:
        """C symbol of the step function; unique per phase so both link into one binary."""
        return self.function.name()


def symbol_name(phase: str, backend: str = "qp") -> str:
    return f"uuv_{phase}_step" if backend == "qp" else f"uuv_{phase}_step_{backend}"


def build_phase_solvers(
    vehicle: VehicleParams,
    mpc: MpcConfig,
    backend: str = "qp",
    model: ControllerModel | None = None,
) -> dict[str, PhaseSolver]:
    """Formulate every phase; backend 'qp' (the phase's QP solver) or 'ipopt' (reference)."""
    model = model or build_controller_model(vehicle, mpc.restoring_variant, mpc.with_lag)
    pinv = allocation_pinv(vehicle.thrusters)
    limit = vehicle.thrusters.max_thrust_N
    solvers = {}
    for phase, spec in mpc.phases.items():
        fn, problem = build_step_function(
            symbol_name(phase, backend), model, spec, pinv, limit, backend
        )
        solvers[phase] = PhaseSolver(phase, spec, fn, problem, backend)
    return solvers
