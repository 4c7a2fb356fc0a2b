"""The step Function's signature, written once: its inputs and outputs by name.

Every phase's step Function (condensed QP, IPOPT reference, NMPC, compiled C) has these
inputs and outputs, in this order, with these names; `call_step` is the one place that
calls one, by name. All arrays are dense and column-major in C.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Generic, TypeVar

import casadi as ca
import numpy as np

from uuv_casadi.buffered import BufferedCall, InputRefused

T = TypeVar("T")

#: The input rule of every controller (Python, the C runtime, the exported C step): a step
#: input that is not finite or beyond this magnitude (in its own SI unit) is refused, not
#: solved. No measurement, reference or command of this vehicle comes near it, and it is the
#: config loader's bound on any number too; rendered exactly into the generated C.
INPUT_LIMIT = 1e12


def admissible(*arrays: Any) -> bool:
    """True if every value of every array (or number) is finite and within +-INPUT_LIMIT:
    the one test a step's inputs pass before anything is solved (NaN fails it)."""
    return all(bool((np.abs(np.asarray(a, dtype=float)) <= INPUT_LIMIT).all()) for a in arrays)


class StepStatus(IntEnum):
    """What the exported C step returns (`casadi.external` raises RuntimeError on any
    non-zero one). Only SOLVED may be applied, and only once `residual` is within the
    tolerance; on any other status the outputs are made safe for a caller that applies
    them anyway: du = 0 (the current command held), d = 0, residual = +inf, y_pred and
    slack NaN. `STATUS_MEANING` says what each means."""

    SOLVED = 0
    SETUP_FAILED = 1
    INPUT_REFUSED = 2
    NOT_FINITE = 3


#: One line per `StepStatus`, for the generated header and README.
STATUS_MEANING = {
    StepStatus.SOLVED: "solved: apply du only if `residual` is within the tolerance",
    StepStatus.SETUP_FAILED: "the QP could not be set up: do not apply",
    StepStatus.INPUT_REFUSED: "an input entry is NaN, infinite or beyond the input limit: "
    "nothing solved, do not apply",
    StepStatus.NOT_FINITE: "the answer (du, d or the residual) is not finite: do not apply",
}

INPUT_MEANING = {
    "x": "estimated controller state (velocities, pose, lag states) now",
    "x_prev": "the same one control period ago",
    "u_start": "commanded forces (ControlLayout.input_names) at the start of the last period",
    "u_end": "commanded forces held now (ZOH: = u_start; FOH: end of the last ramp)",
    "ref": "reference of the outputs (ControlLayout.outputs) at steps 1..Np [m, rad]",
    "depth_limit": "largest allowed depth at steps 1..Np [m] (the mother ship's deck)",
    "psi_ms": "mother ship heading [rad]",
    "du_guess": "warm start for the moves (the previous plan, shifted)",
    "d_prev": "the previous step's output d (zeros on the first step)",
    "d_gain": "low-pass gain g in (0, 1] on the one-step residual (1 on the first step)",
    "current": "estimated current, NED [m/s] (zeros: the paper's still-water model)",
}
OUTPUT_MEANING = {
    "du": "input moves; apply u_end + du[:, 0]",
    "y_pred": "predicted outputs at steps 1..Np",
    "slack": "slack of each soft constraint family",
    "residual": "largest constraint violation of the returned point (check it)",
    "d": "filtered one-step residual; pass it back as d_prev next step",
}


@dataclass(frozen=True)
class StepInputs(Generic[T]):
    """The step's inputs (numbers for a call, CasADi symbols for the formulation).

    Shapes: x, x_prev, d_prev (n); u_start, u_end (m); ref (p x Np); depth_limit (1 x Np);
    psi_ms, d_gain (scalars); du_guess (m x Nc); current (3), for a vehicle commanding m
    forces with p outputs (the paper's: m = p = 5, n = 20). See `INPUT_MEANING`.
    """

    x: T
    x_prev: T
    u_start: T
    u_end: T
    ref: T
    depth_limit: T
    psi_ms: T
    du_guess: T
    d_prev: T
    d_gain: T
    current: T

    def values(self) -> list[T]:
        """The inputs in signature order."""
        return [getattr(self, name) for name in STEP_INPUTS]

    def as_dict(self) -> dict[str, T]:
        return {name: getattr(self, name) for name in STEP_INPUTS}


@dataclass(frozen=True)
class StepOutputs(Generic[T]):
    """The step's outputs: du (m x Nc), y_pred (p x Np), slack (n_soft), residual (1), d (n).
    See `OUTPUT_MEANING`."""

    du: T
    y_pred: T
    slack: T
    residual: T
    d: T

    def values(self) -> list[T]:
        return [getattr(self, name) for name in STEP_OUTPUTS]


STEP_INPUTS = tuple(f.name for f in dataclasses.fields(StepInputs))
STEP_OUTPUTS = tuple(f.name for f in dataclasses.fields(StepOutputs))
assert set(INPUT_MEANING) == set(STEP_INPUTS) and set(OUTPUT_MEANING) == set(STEP_OUTPUTS)


def check_signature(function: ca.Function) -> None:
    """Raise ValueError unless `function` has exactly the step's input and output names
    (a mismatch would otherwise fail every call by name)."""
    names = (tuple(function.name_in()), tuple(function.name_out()))
    if names != (STEP_INPUTS, STEP_OUTPUTS):
        raise ValueError(
            f"{function.name()}: expected inputs {STEP_INPUTS} and outputs {STEP_OUTPUTS}, "
            f"got {names}"
        )


def step_function(
    name: str, inputs: StepInputs, outputs: StepOutputs, opti: ca.Opti | None = None
) -> ca.Function:
    """The CasADi Function (or `Opti.to_function`) with the signature's names and order."""
    make = ca.Function if opti is None else opti.to_function
    return make(name, inputs.values(), outputs.values(), list(STEP_INPUTS), list(STEP_OUTPUTS))


def call_step(function: ca.Function, inputs: StepInputs[Any]) -> StepOutputs[np.ndarray]:
    """Evaluate a step Function on numeric inputs, by input name; numpy outputs."""
    out = function.call(inputs.as_dict())
    return StepOutputs(**{name: np.array(out[name]) for name in STEP_OUTPUTS})


class StepCaller:
    """The hot-path call of one step Function: a `BufferedCall` by the signature's names,
    so a call costs copying the inputs in and the outputs out (about 10 us) instead of
    building DMs from numpy and back (about 190 us for the compiled step). Same results
    and output shapes as `call_step`; raises RuntimeError if the Function reports a
    failure."""

    def __init__(self, function: ca.Function, call: BufferedCall | None = None) -> None:
        check_signature(function)
        self.function = function
        self._call = BufferedCall(function) if call is None else call
        self._shapes = [function.size_out(i) for i in range(function.n_out())]
        self._outputs = [  # the output buffers as shaped views (a call copies them)
            self._call.outputs[name].reshape(shape, order="F")
            for name, shape in zip(STEP_OUTPUTS, self._shapes, strict=True)
        ]

    def __call__(
        self, inputs: StepInputs[Any], within: float | None = None
    ) -> StepOutputs[np.ndarray] | None:
        """The step's outputs; None (nothing solved) if `within` is given and an input is
        not finite or beyond +-within (`INPUT_LIMIT`: the `admissible` test on the loaded
        buffer, one reduction, or the compiled step's own test of the same rule)."""
        call = self._call
        call.load_inputs(inputs)
        refuses = call.refuses_beyond is not None and within == call.refuses_beyond
        if within is not None and not refuses:
            if not bool((np.abs(call.inputs) <= within).all()):
                return None
        try:
            call.run()
        except InputRefused:
            if refuses:
                return None
            raise
        du, y_pred, slack, residual, d = self._outputs
        return StepOutputs(du.copy(), y_pred.copy(), slack.copy(), residual.copy(), d.copy())

    @property
    def buffered(self) -> BufferedCall:
        """The call on the buffers (`BufferedCall`, or the compiled step's `LoadedCall`)."""
        return self._call

    @property
    def iterations(self) -> int | None:
        """The QP solver's iterations in the last call, if the step reports them (the
        compiled DAQP step does: `codegen.loaded`)."""
        return self._call.iterations

    def reset(self) -> None:
        """Forget what the last calls leave for the next one (the compiled DAQP step's
        working set): the next call starts cold. A controller calls it when it starts, on a
        phase swap and after a failed step."""
        self._call.reset()
