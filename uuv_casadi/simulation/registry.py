"""The controllers a mission can fly, one builder per `ControllerKind`.

Adding a controller: a `ControllerKind` member (`controller/interface.py`), its class (any
object with the `Controller` protocol), and one `@register` builder here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from uuv_casadi.codegen.cache import build_root
from uuv_casadi.codegen.compiled import compiled_solver
from uuv_casadi.codegen.controller_export import sil_program
from uuv_casadi.codegen.generate import step_iteration_limit
from uuv_casadi.codegen.pil_image import pil_image
from uuv_casadi.controller.interface import (
    Controller,
    ControllerKind,
    ControllerLost,
    LostController,
    StepSpec,
)
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.controller.pid import PidBaseline
from uuv_casadi.controller.pil import PilController
from uuv_casadi.controller.sil import RuntimeContract, SilController
from uuv_casadi.errors import UserError
from uuv_casadi.formulation.phase import MpcConfig, Phase, PredictionModel
from uuv_casadi.formulation.qp import Formulation
from uuv_casadi.formulation.solvers import Execution, PhaseSolver, build_phase_solvers
from uuv_casadi.memo import BuildCache
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.scenario import Scenario

Builder = Callable[[Scenario, Execution], Controller]
_BUILDERS: dict[ControllerKind, Builder] = {}


def register(kind: ControllerKind) -> Callable[[Builder], Builder]:
    def decorate(builder: Builder) -> Builder:
        _BUILDERS[kind] = builder
        return builder

    return decorate


def registered_kinds() -> frozenset[ControllerKind]:
    """The controller kinds that have a builder."""
    return frozenset(_BUILDERS)


def build_controller(
    scenario: Scenario, kind: ControllerKind, execution: Execution | None = None
) -> Controller:
    """The `kind` controller for this scenario; `execution` overrides where its MPC steps
    run (default: the scenario's `controllers.qlpv_backend`). An out-of-process controller
    lost at its handshake is a `LostController`: the mission it flies ends as
    ``controller_lost`` at its first step."""
    kind = ControllerKind(kind)
    where = Execution(execution or scenario.settings.controllers.qlpv_backend)
    return _BUILDERS[kind](scenario, where)


def traditional_mpc_config(scenario: Scenario) -> MpcConfig:
    """controllers.mpc if given, else the proposed MPC's short phase for both phases with the
    traditional model (fixed step, no lag, restoring terms dropped)."""
    given = scenario.settings.controllers.mpc
    if given is not None:
        return given
    short = scenario.mpc.phases[Phase.SHORT]
    return MpcConfig(
        model=PredictionModel.TRADITIONAL, phases={Phase.LONG: short, Phase.SHORT: short}
    )


#: Phase solvers by (vehicle, MPC, execution, cache folder): formulating and loading them
#: takes ~0.3 s, once per process instead of once per campaign trial.
_SOLVERS: BuildCache[dict[Phase, PhaseSolver]] = BuildCache()


def _phase_solvers(
    scenario: Scenario, mpc: MpcConfig, execution: Execution
) -> dict[Phase, PhaseSolver]:
    """The condensed-QP phase solvers of `mpc` (compiled for Execution.C), from the
    process's cache: each call gets its own copies (their own call buffers)."""

    def build() -> dict[Phase, PhaseSolver]:
        solvers = build_phase_solvers(scenario.vehicle, mpc)
        if execution is Execution.C:
            solvers = {phase: compiled_solver(s) for phase, s in solvers.items()}
        return solvers

    key = repr((scenario.vehicle, mpc, execution, str(build_root())))
    return {phase: dataclasses.replace(s) for phase, s in _SOLVERS.get(key, build).items()}


def _condensed_mpc(scenario: Scenario, mpc: MpcConfig, execution: Execution) -> MpcController:
    lag = scenario.vehicle.thrusters.lag if mpc.with_lag else None
    return MpcController(_phase_solvers(scenario, mpc, execution), lag)


@register(ControllerKind.PID)
def _pid(scenario: Scenario, execution: Execution) -> Controller:
    try:
        config = scenario.settings.controllers.pid.for_vehicle(scenario.vehicle)
        return PidBaseline(config, control_layout(scenario.vehicle))
    except ValueError as exc:
        raise UserError(f"{scenario.path}: {exc}") from None


@register(ControllerKind.MPC)
def _traditional(scenario: Scenario, execution: Execution) -> Controller:
    return _condensed_mpc(scenario, traditional_mpc_config(scenario), execution)


@register(ControllerKind.QLPV_MPC)
def _qlpv(scenario: Scenario, execution: Execution) -> Controller:
    return _condensed_mpc(scenario, scenario.mpc, execution)


@register(ControllerKind.NMPC)
def _nmpc(scenario: Scenario, execution: Execution) -> Controller:
    """IPOPT through Opti runs in CasADi whatever `execution` says (nothing to compile)."""
    mpc = scenario.mpc
    solvers = build_phase_solvers(scenario.vehicle, mpc, Formulation.NMPC)
    return MpcController(solvers, scenario.vehicle.thrusters.lag if mpc.with_lag else None)


@register(ControllerKind.SIL)
def _sil(scenario: Scenario, execution: Execution) -> Controller:
    """The QLPV-MPC as the C runtime in its own process (`uuv_sil`, built once per
    content hash from the same export `uuv-casadi codegen` writes), every answer held to
    the contract of the phases it was built from."""
    program = sil_build(scenario)
    contract = RuntimeContract.of(_phase_solvers(scenario, scenario.mpc, Execution.CASADI))
    phases, log = tuple(scenario.mpc.phases), program.parent / "uuv_sil.log"
    try:
        return SilController(program, phases, log=log, contract=contract)
    except ControllerLost as lost:
        return LostController(lost, _step_specs(scenario.mpc))


@register(ControllerKind.PIL)
def _pil(scenario: Scenario, execution: Execution) -> Controller:
    """The QLPV-MPC as the C runtime on the emulated Cortex-M7 board (`codegen.pil_image`),
    its image built once per content hash, its answers held to the same contract."""
    mpc = scenario.mpc
    solvers = _phase_solvers(scenario, mpc, Execution.CASADI)
    target = scenario.settings.target  # the board and precision (default: M7, double)
    image = pil_image(
        solvers, scenario.vehicle, mpc.with_lag, str(scenario.path), target.board,
        target.precision,
    )  # fmt: skip
    limits = {phase: step_iteration_limit(solver) for phase, solver in solvers.items()}
    contract, log = RuntimeContract.of(solvers), image.elf.parent / "pil.log"
    try:
        return PilController(
            image, tuple(mpc.phases), limits, log=log, contract=contract,
            clock_hz=target.clock_hz,
        )  # fmt: skip
    except ControllerLost as lost:
        return LostController(lost, _step_specs(mpc))


def _step_specs(mpc: MpcConfig) -> dict[Phase, StepSpec]:
    """The configured phases' grids (a `LostController` flies on them)."""
    return {phase: StepSpec(s.dt, s.horizon, s.hold) for phase, s in mpc.phases.items()}


def sil_build(scenario: Scenario) -> Path:
    """The scenario's `uuv_sil` program (from the cache, built if missing)."""
    mpc = scenario.mpc
    solvers = _phase_solvers(scenario, mpc, Execution.CASADI)  # the graphs it is built from
    return sil_program(solvers, scenario.vehicle, mpc.with_lag, str(scenario.path))
