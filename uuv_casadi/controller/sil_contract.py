"""What the parent accepts from a C runtime over the SIL frames: every response checked once.

A runtime in another process (`controller.sil`: `uuv_sil` on a pipe, the emulated board on
its UART) may be crashed, foreign, miscompiled or garbled, and then answers anything. So
no value of a response is used before it is held to what a build of the flown phases must
answer (`RuntimeContract`, from the phase solvers the runtime was generated from):

- **HELLO** (`check_hello_head`, `check_hello`): every size a finite integer in range
  before a frame is laid out from it (a garbled head never sizes a read or an array), the
  protocol version, the vehicle's sizes, the maximum horizon and slack count, the number of
  phases, and per phase the period, hold, horizon, moves and slack count the configuration
  states.
- **STEP** (`check_step`): the status's flags known and consistent with `ok`, the phase
  asked for, its period (within `PERIOD_TOLERANCE`), hold, horizon and slack count, every
  count a finite integer, the failure counters advancing by this step alone, the solve time
  finite and within the step's timeout, both forces finite and every thruster's force
  within its limit (`ThrustLimits`, the rule the runtime scales back to, with
  `THRUST_MARGIN` of rounding), the predictions and slacks finite when `ok`.
- **RECONFIGURE** (`check_reconfigure`): the runtime accepts an allocation that passed the
  parent's own checks (status UUV_OK); from then on the steps' forces are held to the new
  limits (`RuntimeContract.reallocated`: the first step's tau_start, commanded before,
  to the old ones).

A violation raises `BadFrame` naming the field, its value and what was expected; the
controller turns it into `ControllerLost`, so the mission ends as ``controller_lost``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from uuv_casadi.codegen.abi import (
    HELLO_HEAD,
    HELLO_PHASE,
    HOLD_CODE,
    SIL_VERSION,
    RuntimeSizes,
    RuntimeStatus,
    sil_frames,
)
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.formulation.command_rule import ThrustLimits
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import INPUT_LIMIT
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE, PhaseSolver

#: A response's period may differ from the configured one by this much, relatively (the
#: runtime's configuration prints it with every digit: any real difference is a wrong build).
PERIOD_TOLERANCE = 1e-9
#: Relative rounding allowed on a thruster's force beyond its limit + tolerance (the
#: runtime scales a command back to exactly its limit; C and numpy round differently).
THRUST_MARGIN = 1e-9
#: The control periods a scenario may configure [s] (the checks of `scenario.settings`).
PERIOD_RANGE_S = (1e-3, 10.0)
#: The most values a frame laid out from a HELLO may have (8 MB): beyond it, garbled.
MAX_FRAME_VALUES = 1_000_000
#: Ranges of a HELLO head's integers (inclusive): plausibility before anything is laid out.
HEAD_RANGES = {
    "version": (SIL_VERSION, SIL_VERSION),
    "max_horizon": (1, 10_000),
    "max_slack": (1, 64),
    "n_measured": (1, 1_000),
    "n_inputs": (1, 100),
    "n_outputs": (1, 100),
    "n_phases": (1, 16),
    "initial_phase": (0, 15),
    "state_bytes": (1, 2**31),
    "stack_bytes": (-1, 2**31),
}
_KNOWN_FLAGS = int(
    RuntimeStatus.FALLBACK
    | RuntimeStatus.REJECTED
    | RuntimeStatus.SAFE_ZERO
    | RuntimeStatus.CLAMPED
    | RuntimeStatus.BAD_ARGUMENT
)
_FALLBACK, _SAFE_ZERO = int(RuntimeStatus.FALLBACK), int(RuntimeStatus.SAFE_ZERO)
_NOT_APPLIED = int(RuntimeStatus.REJECTED | RuntimeStatus.SAFE_ZERO)
#: The most QP iterations a response may report (DAQP's cold limit is 1000 per solve).
MAX_QP_ITERATIONS = 1_000_000


class BadFrame(ValueError):
    """A response that breaks the contract: its field, value and what was expected."""


@dataclass(frozen=True)
class SilPhase:
    """One phase as a runtime runs it: period dt [s], input hold, horizon and moves
    (steps), soft-constraint (slack) count."""

    dt: float
    hold: Hold
    horizon: int
    moves: int
    n_slack: int

    @classmethod
    def from_hello(cls, row: np.ndarray) -> SilPhase:
        """A phase's row of a HELLO response (`abi.HELLO_PHASE`), checked plausible (the
        row's own ranges; `check_hello` then compares it with the configuration)."""
        v = dict(zip(HELLO_PHASE, row, strict=True))
        dt = float(v["dt"])
        low, high = PERIOD_RANGE_S
        if not low <= dt <= high:  # NaN fails too
            raise BadFrame(f"a phase's dt {dt!r} s, expected {low:g} to {high:g} s")
        codes = sorted(HOLD_CODE.values())
        hold_code = _integer("hold", v["hold"], codes[0], codes[-1])
        hold = next(h for h, c in HOLD_CODE.items() if c == hold_code)
        horizon = _integer("horizon", v["horizon"], 1, HEAD_RANGES["max_horizon"][1])
        moves = _integer("moves", v["moves"], 1, horizon)
        n_slack = _integer("n_slack", v["n_slack"], 0, HEAD_RANGES["max_slack"][1])
        return cls(dt, hold, horizon, moves, n_slack)


@dataclass(frozen=True)
class RuntimeContract:
    """What a runtime built from the flown phases must answer: each phase as it runs it
    (in the runtime's order), the frames' sizes (maximum horizon H, slack count S, the
    vehicle's `RuntimeSizes`) and the thrust limits its commands are held to (None: only
    finite and within ±`INPUT_LIMIT`, for a runtime whose configuration is not known
    here, whose HELLO then states the phases)."""

    specs: Mapping[Phase, SilPhase]
    max_horizon: int
    max_slack: int
    sizes: RuntimeSizes
    limits: ThrustLimits | None = None
    #: The limits a step's tau_start is held to, if not `limits`: the ones in force when it
    #: was commanded (the step after a RECONFIGURE; `reallocated`).
    start_limits: ThrustLimits | None = None

    @functools.cached_property
    def thrust_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The most each thruster's force may be [N] (columns): its limit + the rule's
        tolerance, + `THRUST_MARGIN` relatively; below, the same for reverse thrust."""
        return _bounds(self.limits)

    def reallocated(self, limits: ThrustLimits) -> RuntimeContract:
        """The contract after a RECONFIGURE to `limits` (the next step's tau_start still
        held to the current ones)."""
        return dataclasses.replace(self, limits=limits, start_limits=self.limits)

    def settled(self) -> RuntimeContract:
        """The contract once a step has run under the current limits."""
        if self.start_limits is None:
            return self
        return dataclasses.replace(self, start_limits=None)

    @classmethod
    def of(cls, solvers: Mapping[Phase, PhaseSolver]) -> RuntimeContract:
        """The contract of the runtime generated from `solvers` (`codegen.controller_export`
        writes its configuration from the same values: H the longest horizon, S the most
        soft families but at least 1)."""
        specs = {
            phase: SilPhase(
                s.spec.dt, s.spec.hold, s.spec.horizon, s.spec.moves,
                len(s.problem.soft_families),
            )
            for phase, s in solvers.items()
        }  # fmt: skip
        controls = {s.problem.control for s in solvers.values()}
        if len(controls) != 1:
            raise ValueError("the phases were formulated for different controlled DOFs")
        return cls(
            specs,
            max(spec.horizon for spec in specs.values()),
            max(1, max(spec.n_slack for spec in specs.values())),
            RuntimeSizes.of(controls.pop()),
            ThrustLimits.of(solvers),
        )


def _integer(name: str, value: float, low: int, high: int) -> int:
    """`value` as an int, if it is a finite whole number in [low, high]."""
    value = float(value)
    if not (math.isfinite(value) and value.is_integer() and low <= value <= high):
        raise BadFrame(f"{name} {value!r}, expected a whole number in [{low}, {high}]")
    return int(value)


def check_hello_head(
    values: np.ndarray, phases: tuple[Phase, ...], expected: RuntimeContract | None
) -> dict[str, int]:
    """A HELLO response's head (`abi.HELLO_HEAD`) as integers, each in `HEAD_RANGES`, one
    phase per phase of `phases`, the build's sizes those of `expected` (if given), and the
    frames they lay out at most `MAX_FRAME_VALUES` values: checked before any read or
    array is sized from them."""
    head = {
        name: _integer(name, value, *HEAD_RANGES[name])
        for name, value in zip(HELLO_HEAD, values, strict=True)
    }
    if head["n_phases"] != len(phases):
        raise BadFrame(f"{head['n_phases']} phases, expected {len(phases)}")
    if head["initial_phase"] >= head["n_phases"]:
        raise BadFrame(f"initial_phase {head['initial_phase']}, expected < {head['n_phases']}")
    sizes = RuntimeSizes(head["n_measured"], head["n_inputs"], head["n_outputs"])
    if expected is not None:
        built = (head["max_horizon"], head["max_slack"], sizes)
        wanted = (expected.max_horizon, expected.max_slack, expected.sizes)
        if built != wanted:
            raise BadFrame(f"a build of (H, S, sizes) {built}, expected {wanted}")
    try:  # sizes of the phases' count only (the response's size does not depend on it)
        frames = sil_frames(head["max_horizon"], head["max_slack"], head["n_phases"], sizes)
    except ValueError as exc:
        raise BadFrame(str(exc)) from None
    largest = max(frames.request.size, frames.response.size)
    if largest > MAX_FRAME_VALUES:
        raise BadFrame(f"frames of {largest} values, expected at most {MAX_FRAME_VALUES}")
    return head


def check_hello(
    head: dict[str, int],
    rows: np.ndarray,
    phases: tuple[Phase, ...],
    expected: RuntimeContract | None,
) -> RuntimeContract:
    """The contract the steps are held to: `expected`, after checking that the HELLO (its
    `head`, checked by `check_hello_head`, and its phase `rows`) states exactly that
    build; or, without one, the HELLO's own phases (plausible, one per phase of
    `phases`)."""
    declared = {phase: SilPhase.from_hello(row) for phase, row in zip(phases, rows, strict=True)}
    sizes = RuntimeSizes(head["n_measured"], head["n_inputs"], head["n_outputs"])
    if expected is None:
        for phase, spec in declared.items():
            if spec.horizon > head["max_horizon"] or spec.n_slack > head["max_slack"]:
                raise BadFrame(f"phase {phase.value}: {spec}, beyond the build's H or S")
        return RuntimeContract(declared, head["max_horizon"], head["max_slack"], sizes)
    if tuple(expected.specs) != phases:
        raise ValueError(f"the contract's phases {tuple(expected.specs)} are not {phases}")
    for phase, spec in declared.items():
        want = expected.specs[phase]
        if (spec.hold, spec.horizon, spec.moves, spec.n_slack) != (
            want.hold, want.horizon, want.moves, want.n_slack,
        ) or abs(spec.dt - want.dt) > PERIOD_TOLERANCE * want.dt:  # fmt: skip
            raise BadFrame(f"phase {phase.value} as {spec}, expected {want}")
    return expected


@dataclass
class StepCounters:
    """The runtime's counters as its last response stated them (a step must advance its
    failure count by exactly its own failure, its refused count by at most one)."""

    failures: int = 0
    rejected: int = 0


def check_step(
    out: dict[str, np.ndarray],
    status: int,
    contract: RuntimeContract,
    phases: tuple[Phase, ...],
    asked: int,
    counters: StepCounters,
    timeout_s: float,
) -> SilPhase:
    """A STEP response's values (`out`, by field) and `status`, held to `contract` for
    the phase index `asked`; returns that phase's spec and advances `counters`."""
    if status < 0 or status & ~_KNOWN_FLAGS:
        raise BadFrame(f"status {status}, expected a combination of {_KNOWN_FLAGS:#x}")
    phase = _integer("phase", out["phase"][0], 0, len(phases) - 1)
    if phase != asked:
        raise BadFrame(f"phase {phase}, expected the phase asked for, {asked}")
    spec = contract.specs[phases[phase]]
    ok = _integer("ok", out["ok"][0], 0, 1)
    if bool(status & _FALLBACK) == bool(ok):
        raise BadFrame(f"ok {ok} with status {status}: a fallback is exactly a step not ok")
    if status & _NOT_APPLIED and ok:
        raise BadFrame(f"ok {ok} with status {status}: refused or zeroed, yet applied")
    dt = float(out["dt"][0])
    if not abs(dt - spec.dt) <= PERIOD_TOLERANCE * spec.dt:  # NaN fails too
        raise BadFrame(f"dt {dt!r} s, expected phase {phases[phase].value}'s {spec.dt!r} s")
    hold = _integer("hold", out["hold"][0], 0, max(HOLD_CODE.values()))
    if hold != HOLD_CODE[spec.hold]:
        raise BadFrame(f"hold {hold}, expected {HOLD_CODE[spec.hold]} ({spec.hold.value})")
    _integer("horizon", out["horizon"][0], spec.horizon, spec.horizon)
    _integer("n_slack", out["n_slack"][0], spec.n_slack, spec.n_slack)
    _integer("qp_iterations", out["qp_iterations"][0], -1, MAX_QP_ITERATIONS)
    failures = _integer("failures", out["failures"][0], 0, 2**53)
    if failures != counters.failures + 1 - ok:
        raise BadFrame(f"failures {failures}, expected {counters.failures + 1 - ok}")
    rejected = _integer("rejected", out["rejected"][0], counters.rejected, counters.rejected + 1)
    solve_us = float(out["solve_us"][0])
    if not 0.0 <= solve_us <= timeout_s * 1e6:
        raise BadFrame(f"solve_us {solve_us!r}, expected 0 to the timeout, {timeout_s:g} s")
    _check_forces(out["tau_start"], out["tau_end"], contract)
    if status & _SAFE_ZERO and np.any(out["tau_end"] != 0.0):
        raise BadFrame("tau_end not zero with status SAFE_ZERO")
    n_y = contract.sizes.n_outputs * spec.horizon
    for name, values in (("y_pred", out["y_pred"][:n_y]), ("slack", out["slack"][: spec.n_slack])):
        if not values.size:
            continue
        if ok and not np.abs(values).max() <= INPUT_LIMIT:  # NaN fails too
            raise BadFrame(f"{name} not finite or beyond {INPUT_LIMIT:g} in a step ok")
        if not ok and np.isinf(values).any():
            raise BadFrame(f"{name} infinite, expected NaN or finite values")
    residual = float(out["residual"][0])
    if ok and not 0.0 <= residual <= RESIDUAL_TOLERANCE:
        raise BadFrame(f"residual {residual!r} in a step ok, expected 0 to {RESIDUAL_TOLERANCE}")
    counters.failures, counters.rejected = failures, rejected
    return spec


def _bounds(limits: ThrustLimits) -> tuple[np.ndarray, np.ndarray]:
    """`RuntimeContract.thrust_bounds` of `limits` [N] (columns)."""
    lower = (limits.lower - limits.tolerance) * (1 + THRUST_MARGIN)
    upper = (limits.upper + limits.tolerance) * (1 + THRUST_MARGIN)
    return lower[:, None], upper[:, None]


def check_reconfigure(status: int) -> None:
    """A RECONFIGURE response's status: the runtime must accept (UUV_OK) an allocation the
    parent checked (`qp.check_allocation`); anything else is a build that refuses it."""
    if status != 0:
        raise BadFrame(f"status {status} to a checked allocation, expected 0 (accepted)")


def _check_forces(tau_start: np.ndarray, tau_end: np.ndarray, contract: RuntimeContract) -> None:
    """Both forces [N, N m] finite, within ±`INPUT_LIMIT` and, with the contract's limits,
    every thruster's force T = pinv tau within `RuntimeContract.thrust_bounds` (tau_start
    within `start_limits`' after a re-allocation)."""
    taus = np.column_stack((tau_start, tau_end))
    if not np.abs(taus).max() <= INPUT_LIMIT:  # NaN fails too
        name = "tau_start" if not np.abs(tau_start).max() <= INPUT_LIMIT else "tau_end"
        values = tau_start if name == "tau_start" else tau_end
        raise BadFrame(f"{name} {np.array2string(values, precision=3)}, expected finite forces")
    if contract.limits is None:
        return
    start = contract.start_limits or contract.limits
    for k, (limits, tau) in enumerate(((start, tau_start), (contract.limits, tau_end))):
        lower, upper = contract.thrust_bounds if limits is contract.limits else _bounds(limits)
        thrust = limits.allocation_pinv @ tau
        inside = (thrust <= upper[:, 0]) & (thrust >= lower[:, 0])
        if not inside.all():
            i = int(np.nonzero(~inside)[0][0])
            raise BadFrame(
                f"{('tau_start', 'tau_end')[k]}: thruster {i}'s force {thrust[i]:.6g} N, "
                f"expected within its limits [{limits.lower[i]:g}, {limits.upper[i]:g}] N"
            )
