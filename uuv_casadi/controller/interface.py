"""The controller contract: what every controller the mission can fly takes and returns.

A controller is stepped once per control period with a `Measurement` (what the vehicle
knows of itself) and a `Reference` (what the mission asks of it over the horizon) and
returns a `Command`. Between steps the mission may `set_phase`; `next_spec` says which
period and horizon the next step will use, so the mission builds the reference on the
right grid. `failures` counts steps whose solve failed (and fell back); `close` ends the
controller's life (a process, for the C runtime in the loop). `reconfigure` hands it a
new thrust allocation and per-unit limits when the mission declares a thruster failed
(`mission.thruster_health`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import StepInputs
from uuv_casadi.frames import unwrap_near
from uuv_casadi.model.layout import ControlLayout

#: Depth limit passed for "no limit" [m] (a QP row needs a finite bound).
NO_DEPTH_LIMIT_M = 1e6


class ControllerKind(str, Enum):
    """The controllers a mission can fly (`simulation.registry` builds them).

    PID: the paper's PID; MPC: the traditional MPC (fixed step, no lag, no restoring
    terms); QLPV_MPC: the proposed per-phase QLPV-MPC; NMPC: the same phases on the
    nonlinear model with IPOPT (a slow reference upper bound); SIL: the QLPV-MPC as the C
    runtime in its own process (`controller.sil`, software-in-the-loop); PIL: the same
    runtime on the emulated Cortex-M7 board, over its UART (`controller.pil`,
    processor-in-the-loop).
    """

    PID = "pid"
    MPC = "mpc"
    QLPV_MPC = "qlpv_mpc"
    NMPC = "nmpc"
    SIL = "sil"
    PIL = "pil"


@dataclass(frozen=True)
class StepSpec:
    """The grid of a controller's next step: period dt [s], horizon (steps), input hold."""

    dt: float
    horizon: int
    hold: Hold


@dataclass(frozen=True)
class Measurement:
    """What the controller knows of the vehicle at the control instant.

    state: the vehicle's `ControlLayout.state` (for the paper's vehicle
    [u, v, w, q, r, x, y, z, theta, psi]; m/s, rad/s, m, rad);
    lag: measured [tau; tau_dot] of the commanded DOFs from the thrusters' rpm feedback,
    or None; current: estimated NED current [m/s], or None (still water).
    """

    state: np.ndarray
    lag: np.ndarray | None = None
    current: np.ndarray | None = None

    @classmethod
    def from_navigation(
        cls,
        navigation: np.ndarray,
        layout: ControlLayout,
        lag: np.ndarray | None = None,
        current: np.ndarray | None = None,
    ) -> Measurement:
        """From own-ship navigation in the `NAVIGATION` layout [eta; nu]."""
        return cls(np.asarray(navigation)[layout.in_navigation], lag, current)


@dataclass(frozen=True)
class Reference:
    """What the mission asks over the horizon, at t + dt .. t + Np dt.

    pose: targets of the vehicle's `ControlLayout.outputs` (for the paper's vehicle
    [x, y, z, theta, psi]; rows x Np; m, rad; attitudes level), psi (the last row) within
    pi of the vehicle's; depth_limit: largest allowed depth (Np,) [m], finite; psi_ms: the
    heading the reference asks for at the first step [rad] (the mother ship's; the UUV's
    own while it has no guidance), on the same branch as pose's psi.
    """

    pose: np.ndarray
    depth_limit: np.ndarray
    psi_ms: float

    @classmethod
    def around(cls, pose: np.ndarray, depth_limit: np.ndarray, psi_now: float) -> Reference:
        """A reference whose headings (the last row) are unwrapped near `psi_now` [rad] (so
        the heading error never jumps by a turn) and whose missing depth limits become
        finite."""
        pose = np.array(pose, dtype=float)
        pose[-1] = unwrap_near(pose[-1], psi_now)
        limit = np.minimum(depth_limit, NO_DEPTH_LIMIT_M)
        return cls(pose, limit, float(pose[-1, 0]))


class ControllerLost(RuntimeError):
    """A controller running outside this process died, hung past its timeout or broke its
    protocol: the mission ends with failure cause ``controller_lost``."""


@dataclass(frozen=True)
class Command:
    """The command for the next period: ZOH holds tau_start; FOH ramps tau_start -> tau_end.

    tau_*: the commanded generalised forces (`ControlLayout.input_names`; N, N m); ok: the
    solve succeeded (else the command is a fallback); residual: its constraint violation;
    slack: per soft family; y_pred: the predicted outputs (rows x Np, NaN on failure);
    inputs: the step Function's inputs of this step (MPCs only); qp_iterations: the QP
    solver's iterations, where the step reports them (the compiled DAQP step), else NaN;
    status: why the solve failed, a `SolveStatus` word ("solved" when ok;
    `controller.step_diagnosis`).
    """

    tau_start: np.ndarray
    tau_end: np.ndarray
    dt: float
    hold: Hold
    phase: Phase
    ok: bool
    residual: float
    slack: np.ndarray
    solve_ms: float
    y_pred: np.ndarray
    inputs: StepInputs | None = field(repr=False, default=None)
    qp_iterations: float = math.nan
    status: str = "solved"


class InProcess:
    """The `Controller` figures of a controller that runs in this process: no exchange
    with another process to time, no C runtime state, nothing to release."""

    @property
    def round_trip_ms(self) -> Sequence[float]:
        return ()

    @property
    def runtime_bytes(self) -> int | None:
        return None

    @property
    def target(self) -> dict[str, Any] | None:
        return None

    def close(self) -> None:
        """Nothing to release: everything lives in this process."""

    def reconfigure(
        self, allocation_pinv: np.ndarray, thrust_lower_N: np.ndarray, thrust_upper_N: np.ndarray
    ) -> None:
        """Allocation only (the default): the controller keeps its own model of the
        thrusters; the mission's allocation (`allocation_pinv`) alone changes what the
        units receive. A controller whose QP constrains the thrusts overrides it
        (`Controller.reconfigure`)."""


class LostController(InProcess):
    """Stands in for an out-of-process controller lost before its first step (its
    handshake unanswered or garbled): the mission flies it like any other, on the
    configured phases' grids (`specs`), and its first step raises the `ControllerLost` it
    was lost with, so the run ends as ``controller_lost`` with its files written. Its
    figures are `InProcess`'s: no exchange timed, no runtime state, no target."""

    def __init__(self, lost: ControllerLost, specs: Mapping[Phase, StepSpec]) -> None:
        self.lost = lost
        self._specs = dict(specs)
        self._phase = next(iter(self._specs))

    @property
    def next_spec(self) -> StepSpec:
        return self._specs[self._phase]

    @property
    def failures(self) -> int:
        return 0

    @property
    def periods(self) -> frozenset[float]:
        return frozenset(spec.dt for spec in self._specs.values())

    @property
    def libraries(self) -> tuple[Path, ...]:
        return ()

    def set_phase(self, phase: Phase) -> None:
        self._phase = phase

    def step(self, measurement: Measurement, reference: Reference) -> Command:
        raise ControllerLost(str(self.lost))

    def reconfigure(
        self, allocation_pinv: np.ndarray, thrust_lower_N: np.ndarray, thrust_upper_N: np.ndarray
    ) -> None:
        """Nothing to reconfigure: its first step raises."""

    def close(self) -> None:
        """Nothing to release: its process was stopped when it was lost."""


@runtime_checkable
class Controller(Protocol):
    """What the mission loop holds; see the module docstring.

    Besides stepping: `periods` are the control periods [s] it may ask for (the plant's
    grids are built for them), `libraries` the compiled artefacts it loaded (a campaign
    ships them to its workers), `round_trip_ms` the wall time of each step's exchange with
    a controller outside this process (empty in-process), `runtime_bytes` the memory of a
    C runtime's state (`uuv_controller_state`; None in-process), `target` the figures of
    a run on an embedded target (`controller.pil`; None elsewhere), `close` releases what
    it holds outside this process (a no-op in-process; safe to call twice), and
    `reconfigure` takes a new allocation and thrust limits after a thruster failure."""

    @property
    def next_spec(self) -> StepSpec: ...

    @property
    def failures(self) -> int: ...

    @property
    def periods(self) -> frozenset[float]: ...

    @property
    def libraries(self) -> tuple[Path, ...]: ...

    @property
    def round_trip_ms(self) -> Sequence[float]: ...

    @property
    def runtime_bytes(self) -> int | None: ...

    @property
    def target(self) -> dict[str, Any] | None: ...

    def set_phase(self, phase: Phase) -> None: ...

    def step(self, measurement: Measurement, reference: Reference) -> Command: ...

    def close(self) -> None: ...

    def reconfigure(
        self, allocation_pinv: np.ndarray, thrust_lower_N: np.ndarray, thrust_upper_N: np.ndarray
    ) -> None:
        """From the next step on, the thrusts are T = allocation_pinv @ tau
        (n_thrusters x n_inputs: a failed unit's row zero, the others the pseudo-inverse
        over the units that remain, `mission.thruster_health.remaining_allocation`) within
        thrust_lower_N <= T <= thrust_upper_N [N] per unit (a failed unit's [0, 0]).

        Called by the mission when its detector declares a unit failed; the mission's own
        allocation changes at the same tick whatever the controller does. A controller
        whose QP constrains the thrusts (`MpcController`, the C runtime, SIL, PIL) puts
        them in its thrust rows and command rule; the PID is allocation only
        (`InProcess`'s default: its forces pass through the mission's new allocation)."""
        ...
