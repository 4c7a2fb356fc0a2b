"""Software-in-the-loop: the C controller runtime (`uuv_sil`) as its own process.

`SilController` is a `Controller` whose `step` sends the measurement and the reference to
the `uuv_sil` process over a pipe and returns the command it answers. The protocol (also
in README): fixed-size little-endian frames, each a 16-byte header

    u32 magic ("UUVQ" request / "UUVR" response), u16 version (1), u16 kind,
    u32 sequence number, u32 arg (request) / i32 status (response)

then float64 values (`request_values` / `response_values` of the build's maximum
horizon H and slack count S; HELLO and SHUTDOWN requests are the header alone).
kind 1 HELLO: the response describes the build (version, H, S, number of phases, the
initial phase, then per phase dt, hold, horizon, moves, slack count). kind 2 STEP: arg
bit 0 = lag measured, bit 1 = current given, bits 8-15 = the phase to fly; values
[horizon, state (10), lag (10), current (3), psi_ms, pose (5 x H, column-major),
depth_limit (H)]; the response values [phase, hold, ok, dt, horizon, n_slack, residual,
failures, rejected, solve_us, tau_start (5), tau_end (5), slack (S), y_pred (5 x H)],
status = the runtime's flags (`uuv_controller.h`). kind 3 SHUTDOWN ends the process. A
process that exits, answers a bad frame or takes longer than the per-step timeout raises
`ControllerLost`: the mission ends with that cause.
"""

from __future__ import annotations

import os
import select
import struct
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uuv_casadi.controller.interface import (
    Command,
    ControllerLost,
    Measurement,
    Reference,
    StepSpec,
)
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.formulation.phase import Phase

VERSION = 1
MAGIC_REQUEST, MAGIC_RESPONSE = 0x51565555, 0x52565555
HELLO, STEP, SHUTDOWN = 1, 2, 3
_HEADER = struct.Struct("<IHHII")
_RESPONSE_HEADER = struct.Struct("<IHHIi")


def request_values(max_horizon: int) -> int:
    return 25 + 6 * max_horizon


def response_values(max_horizon: int, max_slack: int) -> int:
    return 20 + max_slack + 5 * max_horizon


@dataclass(frozen=True)
class SilPhase:
    dt: float
    hold: Hold
    horizon: int
    moves: int
    n_slack: int


class SilController:
    """The C runtime in a child process, driven frame by frame (see the module docstring).

    `runner` prefixes the command (e.g. ``("qemu-aarch64",)`` for an aarch64 build);
    `timeout_s` bounds each step's round trip. `round_trip_ms` and `solve_ms` record, per
    step, the wall time seen here and the solve time the runtime measured itself.
    """

    def __init__(
        self,
        program: Path,
        phases: tuple[Phase, ...],
        runner: tuple[str, ...] = (),
        timeout_s: float = 5.0,
        log: Path | None = None,
        max_failures: int = 0,
    ) -> None:
        self.program = Path(program)
        self.timeout_s = timeout_s
        self.round_trip_ms: list[float] = []
        self.solve_ms: list[float] = []
        self._phases = phases
        self._seq = 0
        self._phase = phases[0]
        self._failures = 0
        self._stderr = open(log, "wb") if log else subprocess.DEVNULL
        args = ["--max-failures", str(max_failures)] if max_failures else []
        self._proc = subprocess.Popen(
            [*runner, str(self.program), *args],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr, bufsize=0,
        )  # fmt: skip
        values = self._exchange(HELLO, 0, np.zeros(0), hello=True)
        self.max_horizon, self.max_slack = int(values[1]), int(values[2])
        self._request = np.zeros(request_values(self.max_horizon))
        self.phase_specs = {
            phase: SilPhase(
                float(values[5 + 5 * i]), Hold.FOH if values[6 + 5 * i] else Hold.ZOH,
                int(values[7 + 5 * i]), int(values[8 + 5 * i]), int(values[9 + 5 * i]),
            )
            for i, phase in enumerate(phases)
        }  # fmt: skip
        self._phase = phases[int(values[4])]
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

    def set_phase(self, phase: Phase) -> None:
        self._pending = phase if phase != self._phase else None

    def step(self, measurement: Measurement, reference: Reference) -> Command:
        phase = self._pending or self._phase
        horizon = self.phase_specs[phase].horizon
        h = self.max_horizon
        req = self._request
        req[:] = 0.0
        req[0] = np.asarray(reference.pose).shape[1] if np.ndim(reference.pose) == 2 else -1
        req[1:11] = measurement.state
        flags = self._phases.index(phase) << 8
        if measurement.lag is not None:
            req[11:21] = measurement.lag
            flags |= 1
        if measurement.current is not None:
            req[21:24] = measurement.current
            flags |= 2
        req[24] = reference.psi_ms
        n = min(int(req[0]) if req[0] > 0 else 0, h)
        req[25 : 25 + 5 * n] = np.ravel(np.asarray(reference.pose)[:, :n], order="F")
        req[25 + 5 * h : 25 + 5 * h + n] = np.ravel(reference.depth_limit)[:n]
        values = self._exchange(STEP, flags, req)
        self._phase, self._pending = self._phases[int(values[0])], None
        self._failures = int(values[7])
        s = self.max_slack
        n_slack, n_out = int(values[5]), int(values[4])
        self.solve_ms.append(values[9] * 1e-3)
        if n_out != horizon or not 0 <= n_slack <= s:
            raise ControllerLost(self._lost(f"answered horizon {n_out}, expected {horizon}"))
        y_pred = values[20 + s : 20 + s + 5 * n_out].reshape((5, n_out), order="F")
        return Command(
            tau_start=values[10:15].copy(), tau_end=values[15:20].copy(), dt=float(values[3]),
            hold=Hold.FOH if values[1] else Hold.ZOH, phase=self._phase, ok=bool(values[2]),
            residual=float(values[6]), slack=values[20 : 20 + n_slack].copy(),
            solve_ms=float(values[9]) * 1e-3, y_pred=y_pred.copy(),
        )  # fmt: skip

    # -- the process --------------------------------------------------------------------
    def _exchange(self, kind: int, arg: int, values: np.ndarray, hello: bool = False):
        self._seq += 1
        frame = _HEADER.pack(MAGIC_REQUEST, VERSION, kind, self._seq, arg)
        if kind == STEP:
            frame += values.astype("<f8", copy=False).tobytes()
        started = time.perf_counter()
        try:
            self._proc.stdin.write(frame)
        except (BrokenPipeError, OSError):
            raise ControllerLost(self._lost("stopped reading requests")) from None
        header = self._read(_RESPONSE_HEADER.size, started)
        magic, version, got_kind, seq, _status = _RESPONSE_HEADER.unpack(header)
        if (magic, version, got_kind, seq) != (MAGIC_RESPONSE, VERSION, kind, self._seq):
            raise ControllerLost(self._lost(f"answered a bad frame (kind {got_kind}, seq {seq})"))
        if hello:  # the frame size is in the frame
            first = self._read(8 * 3, started)
            h, s = int(np.frombuffer(first, "<f8")[1]), int(np.frombuffer(first, "<f8")[2])
            rest = self._read(8 * (response_values(h, s) - 3), started)
            out = np.frombuffer(first + rest, "<f8").copy()
        else:
            count = response_values(self.max_horizon, self.max_slack)
            out = np.frombuffer(self._read(8 * count, started), "<f8").copy()
        if kind == STEP:
            self.round_trip_ms.append((time.perf_counter() - started) * 1e3)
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
