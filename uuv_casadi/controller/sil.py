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
request's values as the program parsed them, running nothing. A process that exits,
answers a bad frame or takes longer than the per-step timeout raises `ControllerLost`:
the mission ends with that cause.
"""

from __future__ import annotations

import math
import os
import select
import struct
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uuv_casadi.codegen.abi import (
    HELLO_HEAD,
    HELLO_PHASE,
    SIL_VERSION,
    RuntimeSizes,
    RuntimeStatus,
    SilFrames,
    hold_of,
    sil_frames,
)
from uuv_casadi.controller.interface import (
    Command,
    ControllerLost,
    Measurement,
    Reference,
    StepSpec,
)
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.formulation.command_rule import MAX_CONSECUTIVE_FAILURES
from uuv_casadi.formulation.phase import Phase

MAGIC_REQUEST, MAGIC_RESPONSE = 0x51565555, 0x52565555
HELLO, STEP, SHUTDOWN, ECHO = 1, 2, 3, 4
_HEADER = struct.Struct("<IHHII")
_RESPONSE_HEADER = struct.Struct("<IHHIi")


@dataclass(frozen=True)
class SilPhase:
    dt: float
    hold: Hold
    horizon: int
    moves: int
    n_slack: int

    @classmethod
    def from_hello(cls, row: np.ndarray) -> SilPhase:
        """A phase's row of the HELLO response (`abi.HELLO_PHASE`)."""
        v = dict(zip(HELLO_PHASE, row, strict=True))
        hold = hold_of(v["hold"])
        return cls(float(v["dt"]), hold, int(v["horizon"]), int(v["moves"]), int(v["n_slack"]))


class SilController:
    """The C runtime in a child process, driven frame by frame (see the module docstring).

    `runner` prefixes the command (e.g. ``("qemu-aarch64",)`` for an aarch64 build);
    `command`, if given, is the whole command line instead (a board's emulator: `pil`);
    `timeout_s` bounds each step's round trip. `round_trip_ms` and `solve_ms` record, per
    step, the wall time seen here and the solve time the runtime measured itself.
    `max_consecutive_failures` configures the runtime's command rule (``--max-failures``;
    the rule and its default are `MpcController`'s); `zeroed` and `clamped` count the
    steps the runtime flagged UUV_SAFE_ZERO and UUV_CLAMPED.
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
    ) -> None:
        self.program = Path(program)
        self.timeout_s = timeout_s
        self.round_trip_ms: list[float] = []
        self.solve_ms: list[float] = []
        self._phases = phases
        self._seq = 0
        self._phase = phases[0]
        self._failures = 0
        self.zeroed = 0
        self.clamped = 0
        self._stderr = open(log, "wb") if log else subprocess.DEVNULL
        if command is None:
            failures = str(int(max_consecutive_failures))
            command = (*runner, str(self.program), "--max-failures", failures)
        self._proc = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
            bufsize=0,
        )  # fmt: skip
        self._frame_order = frame_order
        self.frames: SilFrames | None = None  # known once HELLO says H and S
        hello = self._exchange(HELLO, 0, np.zeros(0))
        self._request = np.zeros(self.frames.request.size)
        self._req = self.frames.request.unpack(self._request)
        rows = hello["phases"].reshape(-1, len(HELLO_PHASE))
        if len(rows) != len(phases):
            raise ControllerLost(self._lost(f"has {len(rows)} phases, expected {len(phases)}"))
        self.phase_specs = {
            phase: SilPhase.from_hello(row) for phase, row in zip(phases, rows, strict=True)
        }
        self._phase = phases[int(hello["initial_phase"][0])]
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
        """The program's stack high-water mark so far [B] (a HELLO now; None where the
        program does not measure it, as on the host)."""
        hello = self._exchange(HELLO, 0, np.zeros(0))
        used = int(hello["stack_bytes"][0])
        return used if used >= 0 else None

    def set_phase(self, phase: Phase) -> None:
        self._pending = phase if phase != self._phase else None

    def step(self, measurement: Measurement, reference: Reference) -> Command:
        phase = self._pending or self._phase
        horizon = self.phase_specs[phase].horizon
        flags = self._pack(measurement, reference, self._phases.index(phase))
        out, status = self._exchange(STEP, flags, self._request, with_status=True)
        self.zeroed += bool(status & RuntimeStatus.SAFE_ZERO)
        self.clamped += bool(status & RuntimeStatus.CLAMPED)
        self._phase, self._pending = self._phases[int(out["phase"][0])], None
        self._failures = int(out["failures"][0])
        n_slack, n_out = int(out["n_slack"][0]), int(out["horizon"][0])
        self.solve_ms.append(out["solve_us"][0] * 1e-3)
        if n_out != horizon or not 0 <= n_slack <= self.max_slack:
            raise ControllerLost(self._lost(f"answered horizon {n_out}, expected {horizon}"))
        n_y = self.sizes.n_outputs
        y_pred = out["y_pred"][: n_y * n_out].reshape((n_y, n_out), order="F")
        return Command(
            tau_start=out["tau_start"].copy(), tau_end=out["tau_end"].copy(),
            dt=float(out["dt"][0]), hold=hold_of(out["hold"][0]),
            phase=self._phase, ok=bool(out["ok"][0]), residual=float(out["residual"][0]),
            slack=out["slack"][:n_slack].copy(), solve_ms=float(out["solve_us"][0]) * 1e-3,
            y_pred=y_pred.copy(), qp_iterations=_iterations(out["qp_iterations"][0]),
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
    def _exchange(
        self, kind: int, arg: int, values: np.ndarray, with_status: bool = False
    ) -> dict[str, np.ndarray] | tuple[dict[str, np.ndarray], int]:
        """One request and its response's values by field (HELLO: the hello layout, which
        also fixes `frames`; ECHO: the request layout)."""
        self._seq += 1
        frame = _HEADER.pack(MAGIC_REQUEST, SIL_VERSION, kind, self._seq, arg)
        if kind in (STEP, ECHO):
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
        if self.frames is None:  # HELLO: its head says how long the frame is
            n_head = len(HELLO_HEAD)
            first = np.frombuffer(self._read(8 * n_head, started), "<f8")
            head = dict(zip(HELLO_HEAD, (int(v) for v in first), strict=True))
            h, s = head["max_horizon"], head["max_slack"]
            sizes = RuntimeSizes(head["n_measured"], head["n_inputs"], head["n_outputs"])
            size = sil_frames(h, s, 1, sizes).response.size
            rest = np.frombuffer(self._read(8 * (size - n_head), started), "<f8")
            values = np.concatenate([first, rest])
            self.frames = sil_frames(h, s, head["n_phases"], sizes, self._frame_order)
            self.max_horizon, self.max_slack, self.sizes = h, s, sizes
            self._state_bytes = head["state_bytes"]
            out = self.frames.hello.unpack(values)
        elif kind == HELLO:  # again: the same layout, with the stack's high-water mark now
            data = self._read(8 * self.frames.response.size, started)
            out = self.frames.hello.unpack(np.frombuffer(data, "<f8").copy())
        else:
            layout = self.frames.request if kind == ECHO else self.frames.response
            data = self._read(8 * layout.size, started)
            out = layout.unpack(np.frombuffer(data, "<f8").copy())
        if kind == STEP:
            self.round_trip_ms.append((time.perf_counter() - started) * 1e3)
        return (out, status) if with_status else out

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

    def _lost(self, what: str) -> str:
        code = self._proc.poll()
        status = "still running" if code is None else f"exit code {code}"
        return f"{self.program.name} {what} ({status})"

    def close(self) -> None:
        """Stop the process (SHUTDOWN, then kill if it does not exit)."""
        if self._proc.poll() is None:
            try:
                self._exchange(SHUTDOWN, 0, self._request)
            except ControllerLost:
                pass
            try:
                self._proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        for stream in (self._proc.stdin, self._proc.stdout):
            if stream:
                stream.close()
        if hasattr(self._stderr, "close"):
            self._stderr.close()

    def __del__(self) -> None:
        proc = getattr(self, "_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()


def _iterations(value: float) -> float:
    """A command's QP iterations (the runtime's -1: not reported -> NaN)."""
    return float(value) if value >= 0 else math.nan
