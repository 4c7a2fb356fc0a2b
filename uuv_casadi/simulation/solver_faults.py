"""The controller's failed steps over a run, in runs of consecutive failures.

Each failed step carries its `SolveStatus` word (`Command.status`). A run of consecutive
failed steps of one status is one `solver_failure` event (its start time, status, steps
and length in seconds), never one event per step; metrics.json's figures
(`metrics.docking.solver_failure_metrics`) count the steps per status and name the first
failure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from uuv_casadi.controller.interface import Command


@dataclass
class FailureRun:
    """Consecutive failed steps of one status: from t_s [s] for duration_s [s]."""

    t_s: float
    status: str
    steps: int = 0
    duration_s: float = 0.0

    def event(self) -> dict:
        """The run as a `solver_failure` event."""
        return {
            "t": self.t_s,
            "kind": "solver_failure",
            "status": self.status,
            "steps": self.steps,
            "duration_s": self.duration_s,
        }


@dataclass
class SolverFaults:
    """The runs of failed steps so far (`record` every step's command at its time)."""

    runs: list[FailureRun] = field(default_factory=list)
    _open: bool = False

    def record(self, t: float, command: Command) -> None:
        """One step's command at t [s]: a failed step extends or starts a run."""
        if command.ok:
            self._open = False
            return
        last = self.runs[-1] if self.runs and self._open else None
        if last is None or last.status != command.status:
            last = FailureRun(t, command.status)
            self.runs.append(last)
        last.steps += 1
        last.duration_s += command.dt
        self._open = True

    def merged(self, events: list[dict]) -> list[dict]:
        """`events` with one `solver_failure` event per run, in time order (a stable sort:
        an event of the same time keeps its place before the run's)."""
        if not self.runs:
            return events
        return sorted([*events, *(run.event() for run in self.runs)], key=lambda e: e["t"])
