"""Every Python–C boundary, stated once: the orders and layouts both sides index by.

Python packs and unpacks by the names here, and the C side indexes by the #defines
rendered from the same statement, so neither side types an index: the step's inputs and
outputs (`formulation.signature`), the compact post's inputs (`formulation.compact`),
the C runtime's public structs (`runtime_structs`: the
measurement, reference and command of `uuv_controller.h`, whose declarations are rendered
into the generated ``uuv_controller_types.h`` with its status flags and hold codes), and
the SIL frames that `uuv_sil` and `controller.sil` exchange (their fields are the structs'
fields, as float64 values). Sizes come from the vehicle's `ControlLayout` (`RuntimeSizes`)
and the build's horizon and slack count.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, IntEnum, IntFlag

import numpy as np

from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.formulation.compact import POST_INPUTS
from uuv_casadi.formulation.signature import STEP_INPUTS, STEP_OUTPUTS
from uuv_casadi.model.layout import ControlLayout

#: The SIL protocol's version (in every frame header); bump it when a layout changes.
SIL_VERSION = 5


@dataclass(frozen=True)
class RuntimeSizes:
    """The vehicle's sizes at the boundary: the measured state, the commanded forces and
    the tracked outputs (`ControlLayout`); the lag states are two per commanded force."""

    n_measured: int
    n_inputs: int
    n_outputs: int

    @classmethod
    def of(cls, control: ControlLayout) -> RuntimeSizes:
        return cls(control.state.size, control.n_inputs, control.n_outputs)

    @property
    def n_lag(self) -> int:
        return 2 * self.n_inputs


@dataclass(frozen=True)
class Order:
    """Names at consecutive indices of an argument array, e.g. a Function's inputs."""

    prefix: str
    names: tuple[str, ...]

    def index(self, name: str) -> int:
        return self.names.index(name)

    def c_defines(self) -> str:
        """`#define <PREFIX>_<NAME> i` for each name."""
        return "\n".join(f"#define {self.prefix}_{n.upper()} {i}" for i, n in enumerate(self.names))


#: The step Function's inputs and outputs (`StepInputs`, `StepOutputs`).
STEP_IN = Order("UUV_STEP_IN", STEP_INPUTS)
STEP_OUT = Order("UUV_STEP_OUT", STEP_OUTPUTS)
#: The compact step's glue: post's inputs after the step's own (`compact.POST_INPUTS`).
POST_EXTRA_IN = Order("POST_EXTRA_IN", POST_INPUTS)
#: The first entries of a DAQP step's iw, kept by the caller between the steps of a phase:
#: `warm` marks a working set the last solve left in iw (the phase's own tag, else
#: anything: zero it to start cold), `iterations` counts DAQP's iterations of the last
#: step, `start` says how it started (`WarmStart`), `allocation` is `ALLOCATION_TAG` once
#: the allocation region of w (``W_PINV``, ``W_THRUST_LOWER``, ``W_THRUST_UPPER``, at the
#: same offsets in every phase) holds the allocation the step uses (anything else: the step
#: writes its nominal one there first).
STEP_IW = Order("UUV_STEP_IW", ("warm", "iterations", "start", "allocation"))
#: iw[UUV_STEP_IW_ALLOCATION]'s mark of an allocation in w: one value for every phase and
#: build, since every phase of a runtime reads the one allocation its work array holds.
ALLOCATION_TAG = 0x414C4C43  # "ALLC"


class WarmStart(IntEnum):
    """How the last step's QP started (iw[UUV_STEP_IW_START])."""

    SKIPPED = 0  # no QP solved: ill-posed data or a failed setup
    COLD = 1  # from the equality constraints alone
    WARM = 2  # from the previous step's working set
    FALLBACK = 3  # the warm start failed or reached its bound: solved cold

    @classmethod
    def c_defines(cls) -> str:
        return "\n".join(f"#define UUV_STEP_START_{k.name} {k.value}" for k in cls)


class CType(str, Enum):
    """A field's C type (a frame's fields are all float64)."""

    DOUBLE = "double"
    INT = "int"
    HOLD = "uuv_hold"  # `HOLD_CODE`


@dataclass(frozen=True)
class Field:
    """`count` values of `ctype` under one name; `scalar` declares one value, not an array
    of one; `note` is the C comment (meaning, units)."""

    name: str
    count: int = 1
    ctype: CType = CType.DOUBLE
    scalar: bool = False
    note: str = ""

    def __post_init__(self) -> None:
        if self.count < 1 or (self.scalar and self.count != 1):
            raise ValueError(f"field {self.name}: {self.count} values")

    def as_values(self) -> Field:
        """The same field as float64 values (how a frame carries it)."""
        return Field(self.name, self.count)

    def c_declaration(self) -> str:
        dims = "" if self.scalar else f"[{self.count}]"
        comment = f" /* {self.note} */" if self.note else ""
        return f"{self.ctype.value} {self.name}{dims};{comment}"


@dataclass(frozen=True)
class Record:
    """Fields laid out one after another. A frame's are float64 values at the offsets
    below; a C struct's (`c_struct`, `prefix` its type name) are laid out by the compiler."""

    prefix: str
    fields: tuple[Field, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    @property
    def size(self) -> int:
        return sum(f.count for f in self.fields)

    def field(self, name: str) -> Field:
        for field in self.fields:
            if field.name == name:
                return field
        raise KeyError(f"{self.prefix} has no field {name!r}")

    def slice(self, name: str) -> slice:
        start = 0
        for field in self.fields:
            if field.name == name:
                return slice(start, start + field.count)
            start += field.count
        raise KeyError(f"{self.prefix} has no field {name!r}")

    def offset(self, name: str) -> int:
        return self.slice(name).start

    def unpack(self, values: np.ndarray) -> dict[str, np.ndarray]:
        """Views of `values` by field name."""
        return {name: values[self.slice(name)] for name in self.names}

    def c_defines(self) -> str:
        """`#define <PREFIX>_<FIELD> offset` and `<PREFIX>_VALUES` (the total)."""
        lines = [f"#define {self.prefix}_{name.upper()} {self.offset(name)}" for name in self.names]
        return "\n".join([*lines, f"#define {self.prefix}_VALUES {self.size}"])

    def c_struct(self) -> str:
        """`typedef struct { ... } <prefix>;`, the fields in order."""
        body = "\n".join(f"    {f.c_declaration()}" for f in self.fields)
        return f"typedef struct {{\n{body}\n}} {self.prefix};"


# -- the C runtime's public types (uuv_controller.h) -----------------------------------

#: The C runtime's hold codes (`uuv_hold`; a HELLO response's and a command's `hold`).
HOLD_CODE = {Hold.ZOH: 0, Hold.FOH: 1}


def hold_of(code: float) -> Hold:
    """The `Hold` of a C hold code (`HOLD_CODE`)."""
    return next(hold for hold, value in HOLD_CODE.items() if value == int(code))


class RuntimeStatus(IntFlag):
    """The status flags `uuv_controller_step` returns (a SIL STEP response's status)."""

    OK = 0
    FALLBACK = 1
    REJECTED = 2
    SAFE_ZERO = 4
    CLAMPED = 8
    BAD_ARGUMENT = 16


#: What each flag means (the generated header's comments; the rule: `MpcController`).
STATUS_NOTE = {
    RuntimeStatus.OK: "the new solution is applied",
    RuntimeStatus.FALLBACK: "the solve failed: the previous plan's next move is applied",
    RuntimeStatus.REJECTED: "a non-finite measurement or reference: not solved",
    RuntimeStatus.SAFE_ZERO: "too many failures in a row: zero force",
    RuntimeStatus.CLAMPED: "the command exceeded the thrust limits and was scaled back",
    RuntimeStatus.BAD_ARGUMENT: "null pointer or a reference of the wrong horizon: zero force",
}


@dataclass(frozen=True)
class RuntimeStructs:
    """The C runtime's measurement, reference and command for a build of maximum horizon
    H and slack count S: the one list of their fields (C declarations: `c_types`)."""

    measurement: Record
    reference: Record
    command: Record

    def c_types(self) -> str:
        """The hold codes, the status flags and the three structs, as C."""
        holds = ", ".join(f"UUV_{hold.name} = {code}" for hold, code in HOLD_CODE.items())
        every = list(RuntimeStatus.__members__.values())  # OK (0) too
        flags = "\n".join(
            f"    UUV_{flag.name} = {flag.value}{',' if flag is not every[-1] else ''}"
            f" /* {STATUS_NOTE[flag]} */"
            for flag in every
        )
        structs = "\n\n".join(
            r.c_struct() for r in (self.measurement, self.reference, self.command)
        )
        return (
            f"typedef enum {{ {holds} }} uuv_hold;\n\n"
            "/* Status of one step (bit flags; 0 = the new solution is applied). */\n"
            f"enum {{\n{flags}\n}};\n\n{structs}"
        )


def runtime_structs(max_horizon: int, max_slack: int, sizes: RuntimeSizes) -> RuntimeStructs:
    """`RuntimeStructs` of a build (`uuv_controller.h`; units SI, arrays column-major)."""
    n_in, n_out = sizes.n_inputs, sizes.n_outputs
    i, d = CType.INT, CType.DOUBLE
    measurement = (
        Field("state", sizes.n_measured, note="the vehicle's ControlLayout.state"),
        Field("has_lag", ctype=i, scalar=True, note="rpm feedback: the lag states are measured"),
        Field("lag", sizes.n_lag, note=f"[tau ({n_in}); tau_dot ({n_in})]"),
        Field("has_current", ctype=i, scalar=True),
        Field("current", 3, note="estimated NED current [m/s]"),
    )
    reference = (
        Field("horizon", ctype=i, scalar=True, note="must equal the phase's Np"),
        Field("pose", n_out * max_horizon, note=f"targets {n_out} x Np at t + dt .. t + Np dt"),
        Field("depth_limit", max_horizon, note="largest allowed depth [m]"),
        Field("psi_ms", ctype=d, scalar=True, note="mother ship heading [rad]"),
    )  # fmt: skip
    command = (
        Field("tau_start", n_in, note="ZOH holds tau_start; FOH ramps start -> end"),
        Field("tau_end", n_in),
        Field("dt", scalar=True, note="control period [s]"),
        Field("hold", ctype=CType.HOLD, scalar=True),
        Field("phase", ctype=i, scalar=True),
        Field("ok", ctype=i, scalar=True, note="the new solution was applied"),
        Field("residual", scalar=True),
        Field("qp_iterations", ctype=i, scalar=True, note="DAQP's iterations; -1: not reported"),
        Field("n_slack", ctype=i, scalar=True),
        Field("slack", max_slack),
        Field("horizon", ctype=i, scalar=True),
        Field("y_pred", n_out * max_horizon, note="NaN when not ok"),
    )
    return RuntimeStructs(
        Record("uuv_measurement", measurement),
        Record("uuv_reference", reference),
        Record("uuv_command", command),
    )


def _values(record: Record, *names: str) -> list[Field]:
    """`record`'s fields `names` as a frame's float64 values."""
    return [record.field(name).as_values() for name in names]


@dataclass(frozen=True)
class SilFrames:
    """The SIL protocol's value layouts for a build of maximum horizon H and slack count S.

    Every frame is a 16-byte header then float64 values. A STEP request holds `request`;
    every response (HELLO, STEP, SHUTDOWN) holds `response` values, HELLO's laid out as
    `hello` (the build's sizes first: the client learns H and S from them); an ECHO
    response holds the request's values as the program parsed them (`request` again:
    the round trip the tests check field by field).
    """

    max_horizon: int
    max_slack: int
    n_phases: int
    request: Record
    response: Record
    hello: Record

    def c_defines(self) -> str:
        """SIL_VERSION and every field's offset, for the C program."""
        phase = "\n".join(f"#define SIL_PHASE_{n.upper()} {i}" for i, n in enumerate(HELLO_PHASE))
        return "\n".join(
            [f"#define SIL_VERSION {SIL_VERSION}", self.request.c_defines(),
             self.response.c_defines(), self.hello.c_defines(),
             f"#define SIL_PHASE_VALUES {len(HELLO_PHASE)}", phase]
        )  # fmt: skip


#: Per phase in a HELLO response, after the build's sizes.
HELLO_PHASE = ("dt", "hold", "horizon", "moves", "n_slack")
#: A HELLO response's head: every size the frames are laid out from comes first.
HELLO_HEAD = (
    "version", "max_horizon", "max_slack", "n_measured", "n_inputs", "n_outputs",
    "n_phases", "initial_phase", "state_bytes", "stack_bytes",
)  # fmt: skip


def sil_frames(
    max_horizon: int,
    max_slack: int,
    n_phases: int,
    sizes: RuntimeSizes,
    order: tuple[int, ...] | None = None,
) -> SilFrames:
    """The frames of a build: a request carries the measurement's and the reference's
    fields, a response the command's and the runtime's counters (`runtime_structs`);
    `order` permutes the request's and the response's fields (a test renders a shuffled
    build to prove nothing depends on the order)."""
    structs = runtime_structs(max_horizon, max_slack, sizes)
    m, r, c = structs.measurement, structs.reference, structs.command
    request = [
        *_values(r, "horizon"), *_values(m, "state", "lag", "current"),
        *_values(r, "psi_ms", "pose", "depth_limit"),
    ]  # fmt: skip
    response = [
        *_values(c, "phase", "hold", "ok", "dt", "horizon", "n_slack", "residual"),
        *_values(c, "qp_iterations"),
        Field("failures"), Field("rejected"), Field("solve_us"),
        *_values(c, "tau_start", "tau_end", "slack", "y_pred"),
    ]  # fmt: skip
    if order is not None:
        request = [request[i] for i in _permutation(order, len(request))]
        response = [response[i] for i in _permutation(order, len(response))]
    hello = [Field(name) for name in HELLO_HEAD] + [Field("phases", len(HELLO_PHASE) * n_phases)]
    response_record = Record("SIL_RES", tuple(response))
    hello_record = Record("SIL_HELLO", tuple(hello))
    if hello_record.size > response_record.size:
        raise ValueError(f"{n_phases} phases do not fit a response of {response_record.size}")
    return SilFrames(
        max_horizon, max_slack, n_phases,
        Record("SIL_REQ", tuple(request)), response_record, hello_record,
    )  # fmt: skip


def reconfigure_frame(n_thrusters: int, n_inputs: int) -> Record:
    """A RECONFIGURE request's values (after its header, whose arg is `n_thrusters`): the
    new allocation, pinv (thrusters x inputs, column-major) and the lower and upper limits
    per thruster [N] (`uuv_controller_reconfigure`'s arguments). Its response is a
    response-sized frame of zeros whose status is the runtime's (UUV_OK or
    UUV_BAD_ARGUMENT)."""
    return Record(
        "SIL_RECONF",
        (
            Field("pinv", n_thrusters * n_inputs),
            Field("lower", n_thrusters),
            Field("upper", n_thrusters),
        ),
    )


def _permutation(order: tuple[int, ...], n: int) -> list[int]:
    """The indices 0..n-1 sorted by `order`'s keys (cycled): a deterministic shuffle."""
    return sorted(range(n), key=lambda i: (order[i % len(order)], i))
