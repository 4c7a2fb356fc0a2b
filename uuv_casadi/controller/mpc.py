"""The per-phase MPC controller: holds every phase's solver, swaps them, never raises.

Per control period it: appends its lag estimate (or the measured lag) to the measured
state, calls the current phase's step Function (in-process CasADi, IPOPT or compiled C:
one signature, `formulation.signature`),
checks the answer (finite, constraint residual below tolerance), applies the first move,
and propagates the lag estimate with the applied input.

Phase swap (`set_phase`): the sampling period and horizon change. The previous plan is
resampled onto the new grid as the warm start, the last state difference is rescaled to
the new period (the incremental model needs x[k-1] one *new* period ago), as is the
filtered one-step residual d, and the first
input after the swap is u_end + du[:, 0] of the new solution: no jump beyond what the new
solution asks for.

The command rule (`MpcController`'s docstring states it; the C runtime, `uuv_controller.c`,
applies the same rule, configured from the same values) decides what a failed or excessive
step commands.

Re-allocation (`reconfigure`, a thruster declared failed): from the next step on the QP's
thrust rows and the command rule hold pinv tau within the new limits. An in-process phase
is formulated again for the new allocation (`PhaseSolver.reallocated`); a compiled one
takes it in place, as a runtime parameter of its generated QP (`LoadedCall.allocate`, the
C runtime's `uuv_controller_reconfigure`): docs/c-runtime.md says why.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from uuv_casadi.controller.interface import Command, InProcess, Measurement, Reference, StepSpec
from uuv_casadi.controller.step_diagnosis import SolveStatus, answer_status, diagnose
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.formulation.command_rule import MAX_CONSECUTIVE_FAILURES, ThrustLimits, phase_lags
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.qp import check_allocation, qp_thrust_limits
from uuv_casadi.formulation.signature import (
    INPUT_LIMIT,
    STEP_OUTPUTS,
    StepInputs,
    StepOutputs,
    StepStatus,
    admissible,
)
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE as RESIDUAL_TOLERANCE
from uuv_casadi.formulation.solvers import Execution, PhaseSolver
from uuv_casadi.model.params import RpmLag


class MpcController(InProcess):
    """Incremental QLPV-MPC over the docking phases (`PhaseSolver`s of equal state size).

    The command rule, applied in this order every step (`uuv_controller.h` states it
    in the same words; the C runtime applies it at the same point of its step):

    1. A step whose solve fails (its inputs refused, the solver failed, or an answer that
       is not finite or whose constraint residual exceeds `RESIDUAL_TOLERANCE`) applies
       the previous plan's next move (zero once the plan is used up) and counts as a
       failure (`failures`; C: UUV_FALLBACK), its `Command.status` saying why
       (`controller.step_diagnosis`); a successful solve resets the run of consecutive
       failures.
    2. After `max_consecutive_failures` failures in a row (0: never, the default of both)
       the command is zero force, every step until a solve succeeds (`zeroed` counts
       them; C: UUV_SAFE_ZERO).
    3. A command with a thruster force (pinv tau) beyond its limit by more than
       RESIDUAL_TOLERANCE is scaled back by the largest factor that brings every such
       force to its limit, or zeroed if one of them is not finite (`ThrustLimits.within`;
       `clamped` counts them; C: UUV_CLAMPED).

    The command is then held (ZOH) or ramped from the previous one (FOH), and the lag
    estimate advanced with it.
    """

    def __init__(
        self,
        solvers: dict[Phase, PhaseSolver],
        lag: RpmLag | None,
        initial_phase: Phase = Phase.LONG,
        tau0: np.ndarray | None = None,
        max_consecutive_failures: int = MAX_CONSECUTIVE_FAILURES,
    ) -> None:
        if initial_phase not in solvers:
            raise ValueError(f"unknown phase {initial_phase!r}; have {sorted(solvers)}")
        if isinstance(max_consecutive_failures, bool) or not (
            isinstance(max_consecutive_failures, int) and max_consecutive_failures >= 0
        ):
            raise ValueError(
                f"max_consecutive_failures must be an int >= 0, got {max_consecutive_failures!r}"
            )
        control = solvers[initial_phase].problem.control
        expected = control.controller(lag is not None).names
        for phase, solver in solvers.items():
            if solver.problem.layout.names != expected:
                raise ValueError(
                    f"phase {phase.value}: the solver's state is {solver.problem.layout.names}, "
                    f"the controller's (lag {'on' if lag else 'off'}) is {expected}"
                )
        self.control = control
        n_inputs = self.n_inputs = control.n_inputs
        self.solvers = solvers
        for solver in solvers.values():
            solver.caller.reset()  # nothing carried over from another controller's run
        self.with_lag = lag is not None
        self.lags = phase_lags(lag, solvers)  # the C configuration's too
        self.thrust_limits = ThrustLimits.of(solvers)
        self.max_consecutive_failures = max_consecutive_failures
        self.phase = initial_phase
        self._failures = 0
        self._consecutive_failures = 0
        self._zeroed = 0
        self._clamped = 0
        self.rejected_inputs = 0  # steps whose inputs broke the rule (`admissible`)
        tau0 = np.zeros(n_inputs) if tau0 is None else np.asarray(tau0, dtype=float)
        self._u_start = tau0.copy()
        self._u_end = tau0.copy()
        lag_gain = lag.dc_gain if lag else 1.0
        self._lag_state = np.concatenate([tau0 * lag_gain, np.zeros(n_inputs)])
        self._x_prev: np.ndarray | None = None
        self._plan: np.ndarray | None = None  # moves of the last successful solution
        self._plan_age = 0
        self._pending_swap: Phase | None = None
        self._d: np.ndarray | None = None  # filtered one-step residual of the last solve

    @property
    def solver(self) -> PhaseSolver:
        return self.solvers[self.phase]

    @property
    def failures(self) -> int:
        """Steps whose solve failed (non-finite or constraint-violating) and fell back."""
        return self._failures

    @property
    def zeroed(self) -> int:
        """Steps commanded zero force after `max_consecutive_failures` failures in a row."""
        return self._zeroed

    @property
    def clamped(self) -> int:
        """Steps whose command was scaled back inside the thrust limits."""
        return self._clamped

    @property
    def periods(self) -> frozenset[float]:
        return frozenset(s.spec.dt for s in self.solvers.values())

    @property
    def libraries(self) -> tuple[Path, ...]:
        """The compiled phase steps' libraries (none for in-process solvers)."""
        return tuple(s.library for s in self.solvers.values() if s.library is not None)

    @property
    def next_spec(self) -> StepSpec:
        """The grid the next `step` uses (the pending phase's after a `set_phase`)."""
        spec = self.solvers[self._pending_swap or self.phase].spec
        return StepSpec(spec.dt, spec.horizon, spec.hold)

    @property
    def plan(self) -> np.ndarray | None:
        """The moves still to come of the last successful plan (inputs x k), or None."""
        if self._plan is None:
            return None
        return self._plan[:, 1 + self._plan_age :].copy()

    def set_phase(self, phase: Phase) -> None:
        """Swap to `phase` at the next `step` (cancels a pending swap if already there)."""
        if phase not in self.solvers:
            raise ValueError(f"unknown phase {phase!r}; have {sorted(self.solvers)}")
        self._pending_swap = phase if phase != self.phase else None

    def reconfigure(
        self, allocation_pinv: np.ndarray, thrust_lower_N: np.ndarray, thrust_upper_N: np.ndarray
    ) -> None:
        """From the next step on, every phase's QP holds each planned thrust pinv u within
        [lower, upper] [N] and rule 3 scales commands back to them (pinv: thrusters x
        inputs, as `ThrustLimits`; a failed unit: its row zero, its limits [0, 0], its QP
        rows posed as `qp.qp_thrust_limits` says). The cost's weights stay the nominal
        ones; every phase's next QP starts cold. ValueError (nothing changed) for a matrix
        of another shape, values not finite or limits not lower <= 0 <= upper."""
        pinv, lower, upper = check_allocation(
            allocation_pinv, thrust_lower_N, thrust_upper_N,
            self.thrust_limits.allocation_pinv.shape,
        )  # fmt: skip
        compiled = [s for s in self.solvers.values() if s.execution is not Execution.CASADI]
        for solver in compiled:
            if not getattr(solver.caller.buffered, "takes_allocation", False):
                raise ValueError(f"{solver.symbol} takes no runtime allocation")
        solvers = {
            phase: solver.reallocated(pinv, lower, upper)
            if solver.execution is Execution.CASADI
            else solver
            for phase, solver in self.solvers.items()
        }
        for solver in compiled:  # the allocation is a runtime parameter of its QP
            solver.caller.buffered.allocate(pinv, *qp_thrust_limits(pinv, lower, upper))
        for solver in solvers.values():
            solver.caller.reset()
        self.solvers = solvers
        self.thrust_limits = ThrustLimits(pinv, lower, upper)

    def full_state(self, state: np.ndarray) -> np.ndarray:
        """The MPC's state: the measured state (`ControlLayout.state`) + the lag estimate."""
        return np.concatenate([state, self._lag_state]) if self.with_lag else np.asarray(state)

    def step(self, measurement: Measurement, reference: Reference) -> Command:
        """One control period on `reference` (targets at t + dt .. t + Np dt).

        With `measurement.lag` (rpm feedback) the lag states are measured; without it the
        controller runs its own lag model on its commands (open loop, blind to the
        quadratic thrust-rpm map). A first-order lag's rate states are unused (no input
        drives them, the forces do not see them; `model.thrusters.lag_state_space`): the
        plant's feedback and the estimate hold them at 0. `measurement.current` enters the
        prediction model.
        """
        state = np.asarray(measurement.state, dtype=float)
        bad_lag = False
        if measurement.lag is not None and self.with_lag:
            lag = np.asarray(measurement.lag, dtype=float)
            bad_lag = not admissible(lag)  # never into the estimate
            if not bad_lag:
                self._lag_state = lag
        if self._pending_swap is not None:
            self._swap(self._pending_swap, state)
        x = self.full_state(state)
        x_prev = x if self._x_prev is None else self._x_prev
        spec = self.solver.spec
        current = measurement.current
        inputs = StepInputs(
            x=x,
            x_prev=x_prev,
            u_start=self._u_start,
            u_end=self._u_end,
            ref=np.asarray(reference.pose),
            depth_limit=np.asarray(reference.depth_limit).reshape(1, -1),
            psi_ms=float(reference.psi_ms),
            du_guess=self._warm_start(spec.moves),
            d_prev=np.zeros_like(x) if self._d is None else self._d,
            d_gain=1.0 if self._d is None else spec.disturbance_gain,
            current=np.zeros(3) if current is None else np.asarray(current, dtype=float),
        )
        started = time.perf_counter()
        out, seen = _NOT_SOLVED, SolveStatus.SOLVER_FAILED
        try:
            solved = None if bad_lag else self.solver.caller(inputs, within=INPUT_LIMIT)
            if solved is None:  # a non-finite or absurd measurement/reference
                self.rejected_inputs += 1
                seen = SolveStatus.INPUT_REFUSED
            else:
                out = solved
        except RuntimeError as exc:
            seen = _raised_status(exc)
        solve_ms = (time.perf_counter() - started) * 1e3
        iterations = self.solver.caller.iterations
        du, y_pred, slack, residual, d = out.values()
        residual = float(residual.flat[0]) if residual.size else float("nan")
        status = answer_status(du, residual) if out is not _NOT_SOLVED else seen
        ok = status is SolveStatus.SOLVED
        if ok:
            self._plan, self._plan_age = du, 0
            self._d = d.ravel()
            move = du[:, 0]
            self._consecutive_failures = 0
        else:
            self._failures += 1
            self._consecutive_failures += 1
            self.solver.caller.reset()  # no working set to start the next QP from
            move = self._fallback_move()
            y_pred = np.full((self.control.n_outputs, spec.horizon), np.nan)
            if status is not SolveStatus.INPUT_REFUSED:
                status = diagnose(self.solver, inputs, status)
        u_new = self._u_end + move
        limit = self.max_consecutive_failures
        if limit > 0 and self._consecutive_failures >= limit:
            u_new = np.zeros(self.n_inputs)
            self._zeroed += 1
        u_new, clamped = self.thrust_limits.within(u_new)
        self._clamped += clamped
        tau_start = self._u_end.copy() if spec.hold is Hold.FOH else u_new
        self._advance_lag(tau_start, u_new)
        self._x_prev = x
        self._u_start, self._u_end = tau_start, u_new
        return Command(
            tau_start=tau_start, tau_end=u_new.copy(), dt=spec.dt, hold=spec.hold,
            phase=self.phase, ok=ok, residual=residual, slack=slack.ravel(), solve_ms=solve_ms,
            y_pred=y_pred, inputs=inputs,
            qp_iterations=math.nan if iterations is None else float(iterations),
            status=status.value,
        )  # fmt: skip

    def _warm_start(self, moves: int) -> np.ndarray:
        """The previous plan shifted by the moves already applied, zero-padded."""
        guess = np.zeros((self.n_inputs, moves))
        if self._plan is not None:
            rest = self._plan[:, 1 + self._plan_age :]
            k = min(moves, rest.shape[1])
            guess[:, :k] = rest[:, :k]
        return guess

    def _fallback_move(self) -> np.ndarray:
        """Next move of the previous plan (zero once the plan is used up)."""
        if self._plan is None:
            return np.zeros(self.n_inputs)
        self._plan_age += 1
        if self._plan_age >= self._plan.shape[1]:
            return np.zeros(self.n_inputs)
        return self._plan[:, self._plan_age]

    def _advance_lag(self, tau_start: np.ndarray, tau_end: np.ndarray) -> None:
        if not self.with_lag:
            return
        state = self._lag_state.reshape(2, self.n_inputs)
        self._lag_state = self.lags[self.phase].advance(state, tau_start, tau_end).ravel()

    def _swap(self, name: Phase, state: np.ndarray) -> None:
        old, new = self.solvers[self.phase].spec, self.solvers[name].spec
        ratio = new.dt / old.dt
        if self._x_prev is not None:
            x = self.full_state(state)
            self._x_prev = x - (x - self._x_prev) * ratio
        if new.hold is Hold.ZOH:
            self._u_start = self._u_end.copy()
        else:
            self._u_start = self._u_end - (self._u_end - self._u_start) * ratio
        if self._plan is not None:
            self._plan = resample_moves(
                self._plan[:, 1 + self._plan_age :], old.dt, new.dt, new.moves
            )
            self._plan = np.hstack(
                [np.zeros((self.n_inputs, 1)), self._plan]
            )  # slot 0 = "already applied"
            self._plan_age = 0
        self.phase = name
        self._pending_swap = None
        self.solver.caller.reset()  # the new phase's QP starts cold
        if self._d is not None:  # a per-step residual: rescale to the new period
            self._d = self._d * ratio


def _raised_status(exc: RuntimeError) -> SolveStatus:
    """A step call that raised: the compiled step's status in its message
    (`codegen.loaded`), else the solver failed."""
    text = str(exc)
    for code, status in _RAISED.items():
        if text.endswith(f"(status {int(code)})"):
            return status
    return SolveStatus.SOLVER_FAILED


_RAISED = {
    StepStatus.SETUP_FAILED: SolveStatus.SETUP_FAILED,
    StepStatus.NOT_FINITE: SolveStatus.NON_FINITE_ANSWER,
}


def _nan() -> np.ndarray:
    value = np.array(np.nan)
    value.flags.writeable = False  # shared by every failed step
    return value


_NOT_SOLVED = StepOutputs(*(_nan() for _ in STEP_OUTPUTS))


def resample_moves(moves: np.ndarray, dt_old: float, dt_new: float, n_new: int) -> np.ndarray:
    """Resample future input moves from period dt_old onto dt_new (n_new moves).

    moves[:, m] is applied at tau = m dt_old from now, so the cumulative input change is
    U(tau) = sum_{m <= tau / dt_old} moves[:, m]; new move j is U(j dt_new) - U((j-1) dt_new).
    """
    if moves.shape[1] == 0:
        return np.zeros((moves.shape[0], n_new))
    csum = np.cumsum(moves, axis=1)
    index = np.floor(np.arange(n_new) * dt_new / dt_old + 1e-9).astype(int)
    sampled = csum[:, np.minimum(index, moves.shape[1] - 1)]
    return np.diff(np.hstack([np.zeros((moves.shape[0], 1)), sampled]), axis=1)
