"""Software-in-the-loop: the C controller runtime (`uuv_sil`) as its own process.

`SilController` is a `Controller` whose `step` sends the measurement and the reference to
the `uuv_sil` process over a pipe and returns the command it answers. The protocol:
fixed-size little-endian frames, each a 16-byte header

    u32 magic ("UUVQ" request / "UUVR" response), u16 version, u16 kind,
    u32 sequence number, u32 arg (request) / i32 status (response)

then float64 values laid out as `codegen.abi.sil_frames` states them for the build's
maximum horizon H and slack count S (the C program indexes by the #defines rendered from
the same statement; HELLO and SHUTDOWN requests are the header alone). kind 1 HELLO: the
response describes the build (version, H, S, number of phases, the initial phase, then
per phase dt, hold, horizon, moves, slack count). kind 2 STEP: arg bit 0 = lag measured,
bit 1 = current given, bits 8-15 = the phase to fly; the request holds the measurement and
the reference, the response the command, status = the runtime's flags
(`abi.RuntimeStatus`). kind 3 SHUTDOWN ends the process. kind 4 ECHO answers a STEP
request's values as the program parsed them, running nothing. kind 5 RECONFIGURE: arg =
the number of thrusters, the request holds a new allocation (`abi.reconfigure_frame`:
pinv, lower, upper), the response's status is `uuv_controller_reconfigure`'s (its values
zeros). A process that cannot
start, exits, answers a frame that breaks its contract (`controller.sil_contract`: every
HELLO and STEP response checked against the configuration before a value is used) or
takes longer than the per-step timeout raises `ControllerLost`: the mission ends with
that cause.
"""

from __future__ import annotations

import math
import os
import select
import stat
import struct
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np

from uuv_casadi.codegen.abi import (
    HELLO_HEAD,
    HELLO_PHASE,
    SIL_VERSION,
    RuntimeSizes,
    RuntimeStatus,
    SilFrames,
    reconfigure_frame,
    sil_frames,
)
from uuv_casadi.controller.interface import (
    Command,
    ControllerLost,
    Measurement,
    Reference,
    StepSpec,
)
from uuv_casadi.controller.sil_contract import (
    BadFrame,
    RuntimeContract,
    SilPhase,
    StepCounters,
    check_hello,
    check_hello_head,
    check_reconfigure,
    check_step,
)
from uuv_casadi.controller.step_diagnosis import runtime_status
from uuv_casadi.formulation.command_rule import MAX_CONSECUTIVE_FAILURES, ThrustLimits
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.qp import check_allocation
from uuv_casadi.safe_files import open_for_write

__all__ = ["RuntimeContract", "SilController", "SilPhase"]

MAGIC_REQUEST, MAGIC_RESPONSE = 0x51565555, 0x52565555
HELLO, STEP, SHUTDOWN, ECHO, RECONFIGURE = 1, 2, 3, 4, 5
_HEADER = struct.Struct("<IHHII")
_RESPONSE_HEADER = struct.Struct("<IHHIi")


class SilController:
    """The C runtime in a child process, driven frame by frame (see the module docstring).

    `runner` prefixes the command (e.g. ``("qemu-aarch64",)`` for an aarch64 build);
    `command`, if given, is the whole command line instead (a board's emulator: `pil`);
    `timeout_s` bounds each exchange's round trip. `contract` is what the build must
    answer (`RuntimeContract.of` the phase solvers it was generated from; without one,
    its HELLO's phases, checked plausible, and forces finite). `log` receives the
    program's stderr (a link planted at that name is removed, never written through).
    `round_trip_ms` and `solve_ms` record, per step, the wall time seen here and the solve
    time the runtime measured itself. `max_consecutive_failures` configures the runtime's
    command rule (``--max-failures``; the rule and its default are `MpcController`'s);
    `zeroed` and `clamped` count the steps the runtime flagged UUV_SAFE_ZERO and
    UUV_CLAMPED. A runtime lost at the handshake raises `ControllerLost` here, its
    process stopped.
    """

    def __init__(
        self,
        program: Path,
        phases: tuple[Phase, ...],
        runner: tuple[str, ...] = (),
        timeout_s: float = 5.0,
        log: Path | None = None,
        max_consecutive_failures: int = MAX_CONSECUTIVE_FAILURES,
        frame_order: tuple[int, ...] | None = None,
        command: tuple[str, ...] | None = None,
        contract: RuntimeContract | None = None,
    ) -> None:
        self.program = Path(program)
        self.timeout_s = timeout_s
        self.round_trip_ms: list[float] = []
        self.solve_ms: list[float] = []
        self._phases = tuple(phases)
        self._seq = 0
        self._phase = self._phases[0]
        self._failures = 0
        self._counters = StepCounters()
        self.zeroed = 0
        self.clamped = 0
        self._frame_order = frame_order
        self._expected = contract
        self.frames: SilFrames | None = None  # known once HELLO says H and S
        self.contract: RuntimeContract | None = None  # what the steps are held to, then
        self._proc: subprocess.Popen | None = None
        self._stderr: BinaryIO | int = open_log(Path(log)) if log else subprocess.DEVNULL
        if command is None:
            failures = str(int(max_consecutive_failures))
            command = (*runner, str(self.program), "--max-failures", failures)
        try:
            self._proc = subprocess.Popen(
                command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
                bufsize=0,
            )  # fmt: skip
        except OSError as exc:
            self._close_log()
            raise ControllerLost(f"{self.program.name} could not start: {exc.strerror}") from None
        try:
            hello = self._exchange(HELLO, 0, np.zeros(0))
        except ControllerLost:
            self._stop()
            raise
        self._request = np.zeros(self.frames.request.size)
        self._req = self.frames.request.unpack(self._request)
        self.phase_specs: dict[Phase, SilPhase] = dict(self.contract.specs)
        self._phase = self._phases[int(hello["initial_phase"][0])]
        self._pending: Phase | None = None

    # -- the Controller protocol -------------------------------------------------------
    @property
    def next_spec(self) -> StepSpec:
        spec = self.phase_specs[self._pending or self._phase]
        return StepSpec(spec.dt, spec.horizon, spec.hold)

    @property
    def failures(self) -> int:
        return self._failures

    @property
    def phase(self) -> Phase:
        return self._phase

    @property
    def periods(self) -> frozenset[float]:
        return frozenset(spec.dt for spec in self.phase_specs.values())

    @property
    def libraries(self) -> tuple[Path, ...]:
        """None loaded here: the program runs in its own process (a campaign ships it
        separately, as a verified cache entry)."""
        return ()

    @property
    def runtime_bytes(self) -> int:
        """sizeof(uuv_controller_state) in the program (its HELLO says) [B]."""
        return self._state_bytes

    @property
    def target(self) -> dict | None:
        """None: the host is no embedded target (`controller.pil` is)."""
        return None

    def stack_bytes(self) -> int | None:
        """The program's stack high-water mark so far [B] (a HELLO now, held to the same
        contract; None where the program does not measure it, as on the host)."""
        hello = self._exchange(HELLO, 0, np.zeros(0))
        used = int(hello["stack_bytes"][0])
        return used if used >= 0 else None

    def set_phase(self, phase: Phase) -> None:
        self._pending = phase if phase != self._phase else None

    def reconfigure(
        self, allocation_pinv: np.ndarray, thrust_lower_N: np.ndarray, thrust_upper_N: np.ndarray
    ) -> None:
        """A RECONFIGURE frame: from the next step on the runtime's QP and command rule
        hold pinv tau within [lower, upper] [N] (`MpcController.reconfigure`'s rule, run by
        `uuv_controller_reconfigure`), and the contract holds its forces to them.
        ValueError (nothing sent) for values `qp.check_allocation` refuses or a matrix not
        the contract's shape; `ControllerLost` if the runtime refuses a checked one."""
        known = self.contract.limits
        shape = None if known is None else known.allocation_pinv.shape
        pinv, lower, upper = check_allocation(
            allocation_pinv, thrust_lower_N, thrust_upper_N, shape
        )
        if pinv.shape[1] != self.sizes.n_inputs:
            raise ValueError(f"expected {self.sizes.n_inputs} columns of pinv, got {pinv.shape}")
        layout = reconfigure_frame(pinv.shape[0], pinv.shape[1])
        values = np.zeros(layout.size)
        packed = layout.unpack(values)
        packed["pinv"][:] = pinv.ravel(order="F")
        packed["lower"][:] = lower
        packed["upper"][:] = upper
        _, status = self._exchange(RECONFIGURE, pinv.shape[0], values, with_status=True)
        self._checked("RECONFIGURE", check_reconfigure, status)
        self.contract = self.contract.reallocated(ThrustLimits(pinv, lower, upper))

    def step(self, measurement: Measurement, reference: Reference) -> Command:
        phase = self._pending or self._phase
        asked = self._phases.index(phase)
        flags = self._pack(measurement, reference, asked)
        out, status = self._exchange(STEP, flags, self._request, with_status=True)
        spec = self._checked(
            "STEP", check_step, out, status, self.contract, self._phases, asked,
            self._counters, self.timeout_s,
        )  # fmt: skip
        self.contract = self.contract.settled()
        self.zeroed += bool(status & RuntimeStatus.SAFE_ZERO)
        self.clamped += bool(status & RuntimeStatus.CLAMPED)
        self._phase, self._pending = phase, None
        self._failures = self._counters.failures
        solve_ms = float(out["solve_us"][0]) * 1e-3
        self.solve_ms.append(solve_ms)
        n_y, n_out = self.sizes.n_outputs, spec.horizon
        y_pred = out["y_pred"][: n_y * n_out].reshape((n_y, n_out), order="F")
        ok, residual = bool(out["ok"][0]), float(out["residual"][0])
        return Command(
            tau_start=out["tau_start"].copy(), tau_end=out["tau_end"].copy(),
            dt=spec.dt, hold=spec.hold, phase=phase, ok=ok,
            residual=residual, slack=out["slack"][: spec.n_slack].copy(),
            solve_ms=solve_ms, y_pred=y_pred.copy(),
            qp_iterations=_iterations(out["qp_iterations"][0]),
            status=runtime_status(ok, status, residual).value,
        )  # fmt: skip

    def echo(self, request: np.ndarray, flags: int) -> tuple[dict[str, np.ndarray], int]:
        """The program's reading of raw request values (ECHO: nothing is run): its values
        by field and the flags it parsed (a test of the frame layout on both sides)."""
        out, status = self._exchange(ECHO, flags, request, with_status=True)
        return out, status

    def _pack(self, measurement: Measurement, reference: Reference, phase_index: int) -> int:
        """Write the STEP request's values by field name; returns its arg flags."""
        req = self._req
        self._request[:] = 0.0
        pose = np.asarray(reference.pose)
        req["horizon"][0] = pose.shape[1] if pose.ndim == 2 else -1
        req["state"][:] = measurement.state
        flags = phase_index << 8
        if measurement.lag is not None:
            req["lag"][:] = measurement.lag
            flags |= 1
        if measurement.current is not None:
            req["current"][:] = measurement.current
            flags |= 2
        req["psi_ms"][0] = reference.psi_ms
        n = min(max(int(req["horizon"][0]), 0), self.max_horizon)
        req["pose"][: self.sizes.n_outputs * n] = np.ravel(pose[:, :n], order="F")
        req["depth_limit"][:n] = np.ravel(reference.depth_limit)[:n]
        return flags

    # -- the process --------------------------------------------------------------------
    def _checked(self, what: str, check: Callable, *args):
        """`check(*args)`, a contract's violation raised as `ControllerLost`."""
        try:
            return check(*args)
        except BadFrame as exc:
            raise ControllerLost(self._lost(f"answered a bad {what} frame: {exc}")) from None

    def _exchange(
        self, kind: int, arg: int, values: np.ndarray, with_status: bool = False
    ) -> dict[str, np.ndarray] | tuple[dict[str, np.ndarray], int]:
        """One request and its response's values by field (HELLO: the hello layout, checked
        against the contract, and the first fixes `frames` and `contract`; ECHO: the
        request layout). A response's header must answer this request, and no byte may
        follow its frame."""
        self._seq += 1
        frame = _HEADER.pack(MAGIC_REQUEST, SIL_VERSION, kind, self._seq, arg)
        if kind in (STEP, ECHO, RECONFIGURE):
            frame += values.astype("<f8", copy=False).tobytes()
        started = time.perf_counter()
        try:
            self._proc.stdin.write(frame)
        except (BrokenPipeError, OSError):
            raise ControllerLost(self._lost("stopped reading requests")) from None
        header = self._read(_RESPONSE_HEADER.size, started)
        magic, version, got_kind, seq, status = _RESPONSE_HEADER.unpack(header)
        if (magic, version, got_kind, seq) != (MAGIC_RESPONSE, SIL_VERSION, kind, self._seq):
            raise ControllerLost(self._lost(f"answered a bad frame (kind {got_kind}, seq {seq})"))
        if kind in (HELLO, SHUTDOWN) and status != 0:
            raise ControllerLost(self._lost(f"answered a bad frame (status {status})"))
        if kind == HELLO:
            out = self._hello(started)
        else:
            layout = self.frames.request if kind == ECHO else self.frames.response
            data = self._read(8 * layout.size, started)
            out = layout.unpack(np.frombuffer(data, "<f8").copy())
        if kind != SHUTDOWN and self._more_bytes():
            raise ControllerLost(self._lost(f"answered more bytes than its frame (kind {kind})"))
        if kind == STEP:
            self.round_trip_ms.append((time.perf_counter() - started) * 1e3)
        return (out, status) if with_status else out

    def _hello(self, started: float) -> dict[str, np.ndarray]:
        """A HELLO response's values: its head checked before the rest is read and laid
        out from it; the first one fixes `frames` and `contract`, a later one must state
        the same build."""
        n_head = len(HELLO_HEAD)
        first = np.frombuffer(self._read(8 * n_head, started), "<f8")
        expected = self._expected if self.frames is None else self.contract
        head = self._checked("HELLO", check_hello_head, first, self._phases, expected)
        sizes = RuntimeSizes(head["n_measured"], head["n_inputs"], head["n_outputs"])
        h, s = head["max_horizon"], head["max_slack"]
        size = sil_frames(h, s, 1, sizes).response.size
        rest = np.frombuffer(self._read(8 * (size - n_head), started), "<f8")
        frames = sil_frames(h, s, head["n_phases"], sizes, self._frame_order)
        out = frames.hello.unpack(np.concatenate([first, rest]))
        rows = out["phases"].reshape(-1, len(HELLO_PHASE))
        contract = self._checked("HELLO", check_hello, head, rows, self._phases, expected)
        if self.frames is None:
            self.frames, self.contract = frames, contract
            self.max_horizon, self.max_slack, self.sizes = h, s, sizes
            self._state_bytes = head["state_bytes"]
        elif head["state_bytes"] != self._state_bytes:
            raise ControllerLost(self._lost("answered a HELLO of another build"))
        return out

    def _read(self, size: int, started: float) -> bytes:
        data = b""
        fd = self._proc.stdout.fileno()
        while len(data) < size:
            left = self.timeout_s - (time.perf_counter() - started)
            ready, _, _ = select.select([fd], [], [], max(0.0, left))
            if not ready:
                raise ControllerLost(self._lost(f"gave no answer within {self.timeout_s:g} s"))
            chunk = os.read(fd, size - len(data))
            if not chunk:
                raise ControllerLost(self._lost("closed its output"))
            data += chunk
        return data

    def _more_bytes(self) -> bool:
        """Whether the program wrote anything after the frame just read (one byte is read
        to tell bytes from end of output, which the next exchange reports)."""
        fd = self._proc.stdout.fileno()
        ready, _, _ = select.select([fd], [], [], 0.0)
        return bool(ready) and bool(os.read(fd, 1))

    def _lost(self, what: str) -> str:
        code = self._proc.poll()
        status = "still running" if code is None else f"exit code {code}"
        return f"{self.program.name} {what} ({status})"

    def close(self) -> None:
        """Stop the process (SHUTDOWN, then kill if it does not exit)."""
        if self._proc.poll() is None and self.frames is not None:
            try:
                self._exchange(SHUTDOWN, 0, self._request)
            except ControllerLost:
                pass
            try:
                self._proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                pass
        self._stop()

    def _stop(self) -> None:
        """Kill the process if it still runs, close its pipes and the log."""
        if self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()
        for stream in (self._proc.stdin, self._proc.stdout):
            if stream:
                stream.close()
        self._close_log()

    def _close_log(self) -> None:
        if hasattr(self._stderr, "close"):
            self._stderr.close()

    def __del__(self) -> None:
        proc = getattr(self, "_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()


def open_log(path: Path) -> BinaryIO:
    """A runtime's stderr log at `path`, in a folder the project owns (the build cache's
    entry), which others may write to: a symbolic or hard link planted at that name is
    removed (the file it points at is left as it is), then the log is opened by
    `safe_files.open_for_write`, which refuses a link planted meanwhile
    (`UnsafePathError`, one line)."""
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        pass
    else:
        if stat.S_ISLNK(info.st_mode) or (stat.S_ISREG(info.st_mode) and info.st_nlink > 1):
            os.unlink(path)
    return open_for_write(path)


def _iterations(value: float) -> float:
    """A command's QP iterations (the runtime's -1: not reported -> NaN)."""
    return float(value) if value >= 0 else math.nan
