"""Every Python–C boundary, stated once: the orders and layouts both sides index by.

Python packs and unpacks by the names here, and the C side indexes by the #defines
rendered from the same statement, so neither side types an index: the step's inputs and
outputs (`formulation.signature`), the QP glue's sub-function orders
(`formulation.condensing`), and the SIL frames that `uuv_sil` and `controller.sil`
exchange. Sizes come from the model's layouts and the build's horizon and slack count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uuv_casadi.formulation.condensing import POST_EXTRA_INPUTS, QP_OUTPUTS
from uuv_casadi.formulation.signature import STEP_INPUTS, STEP_OUTPUTS
from uuv_casadi.model.layout import CONTROLLER, LAG_NAMES, LAG_RATE_NAMES, N_INPUTS, N_OUTPUTS

#: The SIL protocol's version (in every frame header); bump it when a layout changes.
SIL_VERSION = 1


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
#: The condensed QP's glue: qp_data's outputs, and post's inputs after the step's own.
QP_DATA_OUT = Order("QP_DATA_OUT", QP_OUTPUTS)
POST_EXTRA_IN = Order("POST_EXTRA_IN", POST_EXTRA_INPUTS)


@dataclass(frozen=True)
class Record:
    """Float64 fields laid out one after another: (name, number of values)."""

    prefix: str
    fields: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.fields)

    def slice(self, name: str) -> slice:
        start = 0
        for field, n in self.fields:
            if field == name:
                return slice(start, start + n)
            start += n
        raise KeyError(f"{self.prefix} has no field {name!r}")

    def offset(self, name: str) -> int:
        return self.slice(name).start

    def unpack(self, values: np.ndarray) -> dict[str, np.ndarray]:
        """Views of `values` by field name."""
        return {name: values[self.slice(name)] for name, _ in self.fields}

    def c_defines(self) -> str:
        """`#define <PREFIX>_<FIELD> offset` and `<PREFIX>_VALUES` (the total)."""
        lines = [
            f"#define {self.prefix}_{name.upper()} {self.offset(name)}" for name, _ in self.fields
        ]
        return "\n".join([*lines, f"#define {self.prefix}_VALUES {self.size}"])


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
HELLO_HEAD = ("version", "max_horizon", "max_slack", "n_phases", "initial_phase")


def sil_frames(
    max_horizon: int, max_slack: int, n_phases: int, order: tuple[int, ...] | None = None
) -> SilFrames:
    """The frames of a build; `order` permutes the request's and the response's fields
    (a test renders a shuffled build to prove nothing depends on the order)."""
    n_lag = len(LAG_NAMES) + len(LAG_RATE_NAMES)
    request = [
        ("horizon", 1), ("state", CONTROLLER.size), ("lag", n_lag), ("current", 3),
        ("psi_ms", 1), ("pose", N_OUTPUTS * max_horizon), ("depth_limit", max_horizon),
    ]  # fmt: skip
    response = [
        ("phase", 1), ("hold", 1), ("ok", 1), ("dt", 1), ("horizon", 1), ("n_slack", 1),
        ("residual", 1), ("failures", 1), ("rejected", 1), ("solve_us", 1),
        ("tau_start", N_INPUTS), ("tau_end", N_INPUTS), ("slack", max_slack),
        ("y_pred", N_OUTPUTS * max_horizon),
    ]  # fmt: skip
    if order is not None:
        request = [request[i] for i in _permutation(order, len(request))]
        response = [response[i] for i in _permutation(order, len(response))]
    hello = [(name, 1) for name in HELLO_HEAD] + [("phases", len(HELLO_PHASE) * n_phases)]
    response_record = Record("SIL_RES", tuple(response))
    hello_record = Record("SIL_HELLO", tuple(hello))
    if hello_record.size > response_record.size:
        raise ValueError(f"{n_phases} phases do not fit a response of {response_record.size}")
    return SilFrames(
        max_horizon, max_slack, n_phases,
        Record("SIL_REQ", tuple(request)), response_record, hello_record,
    )  # fmt: skip


def _permutation(order: tuple[int, ...], n: int) -> list[int]:
    """The indices 0..n-1 sorted by `order`'s keys (cycled): a deterministic shuffle."""
    return sorted(range(n), key=lambda i: (order[i % len(order)], i))
