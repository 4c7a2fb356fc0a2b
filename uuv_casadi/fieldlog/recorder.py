"""A run's log as MCAP in ROS 2 message types (`topics.TOPICS`), recorded as the run flies.

`McapRecorder` is the mission loop's `RunObserver` and takes its timeseries rows. It only
collects what each hook shows (plain numbers, in batches); `writer.LogWriter` turns them
into messages and writes the file, in a second process (`writer.serve`, fed on its stdin
by a thread) unless told to write in line (`in_process`). Rows come in blocks
(`LOG_BLOCK`), so topics interleave in the file, each in time order; the summary's index
gives readers time order across them. Needs the `[mcap]` extra.

The writer is its own process group (Ctrl-C at a terminal reaches the run, not it) and
finishes the file whenever its input ends; `started` waits until the file is begun, so
from the first step on the file holds its schemas, channels and metadata, and a run
interrupted at any moment leaves a finished log of the steps it flew (zero, or more).
"""

from __future__ import annotations

import json
import math
import os
import pickle
import queue
import select
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uuv_casadi import __version__
from uuv_casadi.controller.interface import Command, Measurement, Reference
from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog.writer import METADATA, LogWriter
from uuv_casadi.frames import wrap_angle
from uuv_casadi.guidance.pose_filter import FixSource
from uuv_casadi.guidance.sensor_suite import SensorTick
from uuv_casadi.mission.onboard import Onboard
from uuv_casadi.model.layout import ETA, ETA_NAMES, NAVIGATION, NU_NAMES
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.scenario import Scenario
from uuv_casadi.scenario.plant_truth import plant_record
from uuv_casadi.simulation.log import thruster_columns

__all__ = ["METADATA", "McapRecorder", "mcap_available", "require_mcap"]

BATCH = 128  # control steps handed to the writer at a time
BEGIN_TIMEOUT_S = 30.0  # at most this long `started` waits for the file to be begun
_MISSING = (
    "the MCAP log needs the optional extra: pip install 'uuv_casadi[mcap]' "
    "(the libraries mcap and mcap-ros2-support)"
)


def mcap_available() -> bool:
    """Whether the `[mcap]` extra is installed."""
    try:
        import mcap_ros2.writer  # noqa: F401
    except ImportError:
        return False
    return True


def require_mcap() -> None:
    if not mcap_available():
        raise UserError(_MISSING)


class McapRecorder:
    """Records one run into `path`; `close` finishes the file (summary, index, metadata)
    and sets `counts` (messages per topic) or `error` (one line: the log is incomplete).
    Its stamps and log times are the run's time after `start_ns` [ns since 1970-01-01 UTC]
    (`messages.start_time_ns`; 0: the simulated clock alone), said in the metadata's
    ``start_time`` when set.

    Made before the controller is built, so the writer starts while it builds; `begun`
    (called by `started`, before the first step) waits for the file's start on disk."""

    def __init__(
        self,
        path: Path,
        scenario: Scenario,
        controller: str,
        seed: int,
        in_process: bool = False,
        start_ns: int = 0,
    ) -> None:
        require_mcap()
        self.path = Path(path)
        self.counts: dict[str, int] = {}
        self.error: str | None = None
        vehicle = scenario.vehicle
        layout = control_layout(vehicle)
        self._thrusters = list(thruster_columns(vehicle, str(scenario.vehicle_path)))
        self._grid: dict[str, dict[str, float]] = {}
        self._stage: str | None = None
        self._phase: str | None = None
        self._items: list[tuple] = []  # fixes and row blocks, as they come
        self._navs: list[tuple[int, np.ndarray]] = []
        self._currents: list[tuple[int, np.ndarray]] = []
        self._decisions: list[tuple[int, np.ndarray, str | None]] = []
        self._steps: list[tuple] = []
        self._no_lag = np.full(2 * len(layout.input_names), np.nan)
        plan = {
            "path": str(self.path), "thrusters": self._thrusters, "scene": _scene(scenario),
            "dofs": list(layout.controlled),  # the DOF of each command input
            "outputs_in_eta": [int(ETA[name]) for name in layout.outputs.names],
            "xyz_in_outputs": layout.outputs.index(("x", "y", "z")).tolist(),
            "feedback": [*layout.input_names, *(f"rate_{n}" for n in layout.input_names)],
            "navigation_variance": (scenario.settings.sensors.navigation.sigmas() ** 2).tolist(),
            "meta": {"toolkit": __version__, "controller": controller, "seed": str(seed),
                     **_plant_meta(scenario)},
            "epoch_ns": int(start_ns),
        }  # fmt: skip
        if start_ns:
            plan["meta"]["start_time"] = m.iso_utc(start_ns)
        self._process: subprocess.Popen | None = None
        self._said = b""  # the writer's stdout read so far (its begun line)
        self._begun = in_process
        if in_process:
            self._writer = LogWriter(plan)
        else:  # a fresh interpreter fed pickles on stdin by a thread: the run never waits
            self._stderr = tempfile.TemporaryFile()  # read only if the writer fails
            self._process = subprocess.Popen(
                [sys.executable, "-m", "uuv_casadi.fieldlog.writer"],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
                start_new_session=True,  # its own group: a terminal's Ctrl-C is the run's
            )  # fmt: skip
            self._outbox: queue.SimpleQueue = queue.SimpleQueue()
            self._feeder = threading.Thread(target=self._feed, daemon=True)
            self._feeder.start()
            self._outbox.put(plan)

    def _feed(self) -> None:
        """Pickle and pipe what the run hands over, until None."""
        stdin = self._process.stdin
        try:
            while (frame := self._outbox.get()) is not None:
                pickle.dump(frame, stdin, protocol=pickle.HIGHEST_PROTOCOL)
                stdin.flush()  # the writer takes each frame as it comes (the plan at once)
            stdin.close()
        except OSError:  # the writer died: `close` reports it
            pass

    def begun(self, timeout_s: float = BEGIN_TIMEOUT_S) -> bool:
        """Wait (at most `timeout_s`) until the writer has begun the file: its header,
        schemas, channels and metadata on disk. False if it failed or is not there yet
        (`close` then says why)."""
        if self._begun or self._process is None:
            return self._begun
        out = self._process.stdout.fileno()
        deadline = time.monotonic() + timeout_s
        while b"\n" not in self._said:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([out], [], [], left)[0]:
                return False
            chunk = os.read(out, 4096)
            if not chunk:  # the writer ended before beginning the file
                return False
            self._said += chunk
        self._begun = self._said.startswith(b'{"begun"')
        return self._begun

    def _put(self, item: tuple) -> None:
        self._items.append(item)

    def _flush(self) -> None:
        """Hand over what was collected, each kind as arrays (a few pickles per block)."""
        items, self._items = self._items, []
        if self._navs:
            times, navs = zip(*self._navs, strict=True)
            items.append(("navs", m.nanoseconds_of(times), np.stack(navs)))
        if self._currents:
            ns, values = zip(*self._currents, strict=True)
            items.append(("currents", np.array(ns, dtype=np.int64), np.stack(values)))
        if self._decisions:
            ns, rods, changes = zip(*self._decisions, strict=True)
            items.append(("decisions", np.array(ns, dtype=np.int64), np.stack(rods), changes))
        start = 0
        steps = self._steps
        for k in range(1, len(steps) + 1):  # one item per horizon length (phase)
            if k == len(steps) or steps[k][4].shape != steps[start][4].shape:
                group = steps[start:k]
                numbers = np.array([g[0] for g in group])
                tau, pose, y_pred, lag = (np.stack([g[i] for g in group]) for i in (3, 4, 5, 6))
                changes = [(g[0][0], g[1]) for g in group if g[1] is not None]  # phases
                stages = [g[2] for g in group]
                items.append(("steps", numbers, changes, stages, tau, pose, y_pred, lag))
                start = k
        self._navs, self._currents, self._decisions, self._steps = [], [], [], []
        if not items:
            return
        if self._process is None:
            for item in items:
                self._writer.take(item)
        else:
            self._outbox.put(items)

    # RunObserver
    def started(self, onboard: Onboard) -> None:
        self.begun()
        self._navs.append((0.0, onboard.own))
        if onboard.current is not None:  # the estimate's start: the replay's too
            self.current_measured(0.0, onboard.current.estimate)

    def sensed(self, tick: SensorTick, used: Sequence[bool], onboard: Onboard) -> None:
        self._navs.append((tick.t, tick.navigation))
        if not tick.fixes:
            return
        ns = m.nanoseconds(tick.t)
        if any(used):  # the estimate changed: as the filter holds it, at its own time
            f = onboard.tracker.filter
            heading = math.nan if f.heading is None else f.heading
            variance = f.covariance.diagonal()[:3]
            state = np.concatenate((f.position, f.velocity, (heading, f.time), variance))
            self._put(("estimate", ns, state))
        for reading, ok in zip(tick.fixes, used, strict=True):
            fix = reading.fix
            usbl = fix.source is FixSource.USBL
            if usbl:
                heading = fix.ship_heading
            else:
                heading = wrap_angle(fix.rel_heading + float(tick.navigation[NAVIGATION["psi"]]))
            sigma = np.broadcast_to(np.asarray(reading.sigma_m, dtype=float), (3,)).tolist()
            detail = [fix.t, fix.time_measured, fix.confidence]
            self._put((
                "fix", ns, usbl, bool(ok), m.nanoseconds(fix.time_measured),
                fix.rel_pos.tolist(), float(heading), sigma, detail,
            ))  # fmt: skip

    def current_measured(self, t: float, measured: np.ndarray) -> None:
        self._currents.append((m.nanoseconds(t), np.array(measured, dtype=float)))

    def decided(self, t: float, rod_tip: np.ndarray, onboard: Onboard) -> None:
        stage = onboard.machine.stage.value
        change = None
        if stage != self._stage:  # a state topic: written when it changes
            self._stage = change = stage
        self._decisions.append((m.nanoseconds(t), np.array(rod_tip, dtype=float), change))

    def stepped(
        self,
        t: float,
        measurement: Measurement,
        command: Command,
        reference: Reference,
        onboard: Onboard,
    ) -> None:
        phase = command.phase.value
        change = None
        if phase != self._phase:
            self._phase = change = phase
            if phase not in self._grid:  # the writer's metadata, also if the run is cut
                self._grid[phase] = {"dt": command.dt, "horizon": reference.pose.shape[1]}
                self._put(("grid", dict(self._grid)))
        slack = max(command.slack.tolist(), default=0.0)
        numbers = (
            m.nanoseconds(t), command.dt, float(command.ok), command.solve_ms,
            command.qp_iterations, slack, command.residual,
        )  # fmt: skip
        lag = self._no_lag if measurement.lag is None else measurement.lag.copy()
        self._steps.append((
            numbers, change, onboard.machine.stage.value, command.tau_end.copy(),
            reference.pose, command.y_pred.copy(), lag,
        ))  # fmt: skip
        if len(self._steps) >= BATCH:
            self._flush()

    def finished(self, block: dict[str, np.ndarray]) -> None:
        """Timeseries rows, as columns: the truth and the thrust."""
        columns = ("t", *ETA_NAMES, *NU_NAMES, "ms_x", "ms_y", "ms_z", "ms_psi",
                   *self._thrusters, *(f"est_{n}" for n in ETA_NAMES))  # fmt: skip
        self._put(("rows", np.stack([block[name] for name in columns], axis=1)))

    def close(self, timeout_s: float = 120.0) -> None:
        """Finish the file; waits for the writer (at most `timeout_s`)."""
        try:
            self._flush()
            if self._process is None:
                self.counts = self._writer.finish(self._grid)
                return
            self._outbox.put({"grid": self._grid})
            self._outbox.put(None)
            self._feeder.join(timeout_s)
            self._process.wait(timeout_s)
            answers = _answers(self._said + self._process.stdout.read())
            self._stderr.seek(0)
            said = self._stderr.read().decode(errors="replace").strip().splitlines()
            self._stderr.close()
            last = said[-1] if said else f"exit code {self._process.returncode}"
            answer = answers[-1] if answers else {"error": f"the writer failed: {last}"}
            self.counts, self.error = answer.get("counts", {}), answer.get("error")
        except Exception as exc:
            self.error = f"{type(exc).__name__}: {exc}"
            if self._process is not None:
                self._process.kill()


def _answers(said: bytes) -> list[dict]:
    """The writer's closing JSON lines in `said` (its begun line and any other text left
    out)."""
    answers = []
    for line in said.decode(errors="replace").splitlines():
        try:
            answer = json.loads(line)
        except ValueError:
            continue
        if isinstance(answer, dict) and "begun" not in answer:
            answers.append(answer)
    return answers


def _plant_meta(scenario: Scenario) -> dict[str, str]:
    """The metadata's ``plant`` (JSON of what was flown instead of the model), only when the
    scenario has a ``plant:`` section (a nominal log's metadata is as before)."""
    if scenario.plant is None:
        return {}
    return {"plant": json.dumps(plant_record(scenario))}


def _scene(scenario: Scenario) -> list[dict[str, Any]]:
    """Hulls, fork, light array and rod tip, each fixed in its body's frame."""
    ship, vehicle = scenario.mothership, scenario.vehicle
    body = vehicle.rigid_body
    along_x = (0.0, math.pi / 2, 0.0)  # a cylinder's axis is its z: turned onto x
    fork = ship.fork.position_m
    return [
        m.marker(0, "mothership", "hull", 3, (0, 0, 0, *along_x),
                 (ship.diameter_m, ship.diameter_m, ship.length_m), (0.6, 0.6, 0.6, 0.8)),
        m.marker(0, "mothership", "fork", 1, (*fork, 0, 0, 0),
                 (0.3, 0.6, ship.fork.entry_height_m), (1.0, 0.5, 0.0, 1.0)),
        m.marker(0, "mothership", "light_array", 2, (*ship.light_array_m, 0, 0, 0),
                 (0.2, 0.2, 0.2), (1.0, 1.0, 0.2, 1.0)),
        m.marker(0, "uuv", "hull", 3, (0, 0, 0, *along_x),
                 (body.diameter_m, body.diameter_m, body.length_m), (0.9, 0.8, 0.1, 0.9)),
        m.marker(0, "uuv", "rod_tip", 2, (*vehicle.docking.rod_tip_m, 0, 0, 0),
                 (0.1, 0.1, 0.1), (1.0, 0.1, 0.1, 1.0)),
    ]  # fmt: skip
