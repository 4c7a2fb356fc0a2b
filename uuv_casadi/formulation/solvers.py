"""Build the step Function of every phase of an `MpcConfig`, once."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import casadi as ca
import numpy as np

from uuv_casadi.buffered import BufferedCall
from uuv_casadi.formulation.phase import MpcConfig, Phase, PhaseSpec
from uuv_casadi.formulation.qp import (
    Formulation,
    StepProblem,
    build_step_function,
    reallocated_step_function,
)
from uuv_casadi.formulation.signature import INPUT_LIMIT as INPUT_LIMIT
from uuv_casadi.formulation.signature import StepCaller, check_signature
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import thrust_allocation
from uuv_casadi.scheduling.qlpv import ControllerModel, build_controller_model

#: A step's answer whose constraint residual exceeds this fails [N, m, rad] (every
#: controller that runs a step, Python or C, applies the same test).
RESIDUAL_TOLERANCE = 1e-4


class Execution(str, Enum):
    """Where a step Function runs: CasADi's in-process virtual machine, or generated C
    compiled and loaded back (`codegen.compiled`)."""

    CASADI = "casadi"
    C = "c"


@dataclass(frozen=True)
class PhaseSolver:
    """One phase's step Function, how it was formulated and where it runs."""

    phase: Phase
    spec: PhaseSpec
    function: ca.Function
    problem: StepProblem
    formulation: Formulation
    execution: Execution = Execution.CASADI
    library: Path | None = None  # the compiled shared object it was loaded from (C only)
    #: How `caller` runs `function` (None: CasADi's FunctionBuffer; a compiled DAQP step:
    #: `codegen.loaded.LoadedCall`, which keeps the working set between calls).
    buffered: Callable[[ca.Function], BufferedCall] | None = None
    #: The model the phase was formulated on (what `reallocated` formulates it again on;
    #: None: a solver that cannot be re-allocated in process).
    model: ControllerModel | None = None

    def __post_init__(self) -> None:
        check_signature(self.function)

    @functools.cached_property
    def caller(self) -> StepCaller:
        """The fast call of `function` (preallocated buffers; see `StepCaller`)."""
        return StepCaller(
            self.function, None if self.buffered is None else self.buffered(self.function)
        )

    @property
    def symbol(self) -> str:
        """C symbol of the step function; unique per phase so both link into one binary."""
        return self.function.name()

    def reallocated(
        self, allocation_pinv: np.ndarray, thrust_lower_N: np.ndarray, thrust_upper_N: np.ndarray
    ) -> PhaseSolver:
        """This in-process phase formulated again for a new allocation (its thrust rows
        pinv @ u in [lower, upper] [N]: `qp.reallocated_step_function`; the weights kept).
        ValueError for a solver running elsewhere (a compiled step takes a new allocation
        in place: `codegen.loaded.LoadedCall.allocate`) or formulated without its model."""
        if self.execution is not Execution.CASADI or self.model is None:
            raise ValueError(f"{self.symbol}: only an in-process solver is formulated again")
        function, problem = reallocated_step_function(
            self.function.name(), self.model, self.spec, self.problem, allocation_pinv,
            thrust_lower_N, thrust_upper_N, self.formulation,
        )  # fmt: skip
        return dataclasses.replace(self, function=function, problem=problem)

    def running(
        self,
        execution: Execution,
        function: ca.Function | None = None,
        library: Path | None = None,
        buffered: Callable[[ca.Function], BufferedCall] | None = None,
    ) -> PhaseSolver:
        """The same solver marked as running on `execution` (with its loaded `function`,
        from `library`, called through `buffered`)."""
        return dataclasses.replace(
            self,
            execution=execution,
            function=self.function if function is None else function,
            library=library,
            buffered=buffered,
        )


def symbol_name(phase: Phase, formulation: Formulation = Formulation.CONDENSED_QP) -> str:
    suffix = "" if formulation is Formulation.CONDENSED_QP else f"_{formulation.value}"
    return f"uuv_{phase.value}_step{suffix}"


def thrust_limits(vehicle: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper): each thruster's thrust limits [N], one entry per thruster, lower <= 0
    <= upper (`Thrusters.lower_N`, `Thrusters.upper_N`)."""
    return vehicle.thrusters.lower_N, vehicle.thrusters.upper_N


def build_phase_solvers(
    vehicle: VehicleParams,
    mpc: MpcConfig,
    formulation: Formulation = Formulation.CONDENSED_QP,
    model: ControllerModel | None = None,
) -> dict[Phase, PhaseSolver]:
    """Formulate every phase of `mpc` (in-process CasADi Functions)."""
    model = model or build_controller_model(vehicle, mpc.restoring_variant, mpc.with_lag)
    pinv = thrust_allocation(vehicle)
    lower, upper = thrust_limits(vehicle)
    solvers = {}
    for phase, spec in mpc.phases.items():
        fn, problem = build_step_function(
            symbol_name(phase, formulation), model, spec, pinv, lower, upper, formulation
        )
        solvers[phase] = PhaseSolver(phase, spec, fn, problem, formulation, model=model)
    return solvers
