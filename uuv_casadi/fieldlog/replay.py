"""`uuv-casadi replay`: a recorded log's navigation, fixes, current and contact fed at
their timestamps through the vehicle's software (`mission.onboard.Onboard`: the pose
filter, the mother-ship tracker, the current estimate, the mission state machine and the
horizon reference), to see what it estimates and decides.

The replay keeps the run's clock: the mission decides every control period of its phase
(the log's grid, else the scenario's phases), and a period's messages are taken in time
order, an instant's navigation before its fixes. A message on the period's sensor grid
takes the grid's time, so a toolkit log replays the floats the run used; the fixes' exact
times come with them (`/uuv/*/fix_detail`). Logs from elsewhere start at their first
navigation message (t = 0).

What a replay may cost is bounded by its log (docs/fieldlog.md#bounds): the recorded grid is
used only if every period is a whole number (>= 1) of the scenario's sensor ticks within
1 ms-10 s and every horizon 1..300 steps (`reader.check_grid`), so the decisions are at
most the replayed span over the shortest period; the span ends at the last navigation
before a gap of more than `MAX_NAVIGATION_GAP_S` and lasts at most `MAX_REPLAY_S`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uuv_casadi.controller.interface import Controller, Measurement, StepSpec
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog.reader import Inputs, RecordedFix, Warnings
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.frames import wrap_angle
from uuv_casadi.guidance.pose_filter import FixSource
from uuv_casadi.guidance.sensor_suite import FixReading, SensorTick
from uuv_casadi.guidance.sensors import RelativeFix
from uuv_casadi.mission.state_machine import TERMINAL_STAGES
from uuv_casadi.model.layout import ETA, NAVIGATION
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.scenario import Scenario
from uuv_casadi.simulation.mission_loop import build_onboard, sensor_ticks

COLUMNS = (
    "t", "phase", "stage", "est_ms_x", "est_ms_y", "est_ms_z", "est_ms_psi",
    "trk_x", "trk_y", "trk_z", "trk_psi", "optical_confidence", "time_since_fix_s",
    "current_n", "current_e",
)  # fmt: skip


_SHIP = ETA.index(("x", "y", "z", "psi"))


@dataclass
class ReplayResult:
    """Per decision a row (`COLUMNS`; est_ms_*: the ship predicted one period on, as the
    run's timeseries has it), the stage decisions (events), the estimator's counts and
    consistency, every fix with whether it was used, and the reader's warnings; `start_ns`:
    the log time [ns] of the replay's t = 0 (its first navigation message)."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    estimator: dict[str, Any] = field(default_factory=dict)
    fixes: list[dict[str, Any]] = field(default_factory=list)
    warnings: dict[str, int] = field(default_factory=dict)
    final_stage: str = ""
    start_ns: int = 0


#: Longest stretch without navigation the replay runs through [s]: the replay ends before it.
MAX_NAVIGATION_GAP_S = 10.0
#: Longest span replayed [s] (a scenario's longest run, one day).
MAX_REPLAY_S = 86_400.0


def _grid(inputs: Inputs, scenario: Scenario, warnings: Warnings) -> dict[Phase, StepSpec]:
    """The control grid per phase: the log's (how it was flown, checked by the reader), if
    its periods lie on the scenario's sensor grid, else the scenario's."""
    recorded = inputs.grid
    tick = scenario.settings.simulation.sensor_tick_s
    for name, spec in recorded.items():
        ratio = spec["dt"] / tick
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            why = (
                f"{name}: dt {spec['dt']:g} s is not a whole multiple of the sensor tick {tick:g} s"
            )
            warnings.add("metadata grid: {} (the scenario's phases used)", why)
            recorded = {}
            break
    out = {}
    for phase, spec in scenario.mpc.phases.items():
        dt, horizon = spec.dt, spec.horizon
        if phase.value in recorded:
            dt, horizon = recorded[phase.value]["dt"], recorded[phase.value]["horizon"]
        out[phase] = StepSpec(dt, horizon, spec.hold)
    for name, spec in recorded.items():  # a phase the scenario lacks
        out.setdefault(Phase(name), StepSpec(spec["dt"], spec["horizon"], Hold.ZOH))
    return out


def _replayed_end(navigation: list[tuple[int, np.ndarray]], warnings: Warnings) -> int:
    """The last navigation time replayed [ns]: before the first gap over
    `MAX_NAVIGATION_GAP_S`, at most `MAX_REPLAY_S` after the first."""
    ns0 = end = navigation[0][0]
    gap_ns, span_ns = m.nanoseconds(MAX_NAVIGATION_GAP_S), m.nanoseconds(MAX_REPLAY_S)
    for ns, _ in navigation[1:]:
        if ns - end > gap_ns:
            at = f"t = {m.seconds(end - ns0):.3f} s for {m.seconds(ns - end):.6g} s"
            warnings.add("navigation stops at {} (the replay ends there)", at)
            break
        end = ns
    if end - ns0 > span_ns:
        warnings.add("navigation spans more than {} s (the replay ends there)", f"{MAX_REPLAY_S:g}")
        end = ns0 + span_ns
    return end


class _Feed:
    """The log's messages merged in time order, taken one control period at a time."""

    def __init__(self, inputs: Inputs, end_ns: int) -> None:
        self.inputs = inputs
        self.ns0 = inputs.navigation[0][0]
        self.end_ns = end_ns - self.ns0
        self._nav = [(ns - self.ns0, nav) for ns, nav in inputs.navigation[1:]]
        self._fixes = [f for f in inputs.fixes if f.ns >= self.ns0]
        self._current = [(ns - self.ns0, v) for ns, v in inputs.current if ns > self.ns0]
        self._i = self._j = self._k = 0

    def initial_current(self) -> np.ndarray | None:
        at_start = [v for ns, v in self.inputs.current if ns == self.ns0]
        return at_start[0] if at_start else None

    def period(self, until_ns: int) -> list[tuple[int, np.ndarray | None, list[RecordedFix]]]:
        """(ns, navigation or None, fixes) per instant up to `until_ns`, in order."""
        instants: dict[int, list] = {}
        while self._i < len(self._nav) and self._nav[self._i][0] <= until_ns:
            ns, nav = self._nav[self._i]
            instants.setdefault(ns, [None, []])[0] = nav
            self._i += 1
        while self._j < len(self._fixes) and self._fixes[self._j].ns - self.ns0 <= until_ns:
            fix = self._fixes[self._j]
            instants.setdefault(fix.ns - self.ns0, [None, []])[1].append(fix)
            self._j += 1
        for entry in instants.values():  # USBL before camera, as the sensors deliver them
            entry[1].sort(key=lambda f: f.source is FixSource.OPTICAL)
        return [(ns, nav, fixes) for ns, (nav, fixes) in sorted(instants.items())]

    def currents(self, until_ns: int) -> list[tuple[int, np.ndarray]]:
        out = []
        while self._k < len(self._current) and self._current[self._k][0] <= until_ns:
            out.append(self._current[self._k])
            self._k += 1
        return out


def replay(
    inputs: Inputs, scenario: Scenario, controller: Controller | None = None
) -> ReplayResult:
    """Feed `inputs` through `scenario`'s vehicle software; what it estimated and decided.

    With a `controller`, it steps open loop on the replayed navigation and reference (its
    own grid, its own solver faults): each row also holds the command it would have given
    (the vehicle's input names, N and N m) and whether its step succeeded."""
    warnings = inputs.warnings.copy()
    feed = _Feed(inputs, _replayed_end(inputs.navigation, warnings))
    grid = _grid(inputs, scenario, warnings)
    cfg = scenario.settings
    initial = feed.initial_current()
    onboard = build_onboard(scenario, np.zeros(3) if initial is None else initial)
    onboard.start(inputs.navigation[0][1])
    machine, tracker = onboard.machine, onboard.tracker
    result = ReplayResult(start_ns=feed.ns0)
    if cfg.controllers.current_estimate and initial is None:
        warnings.add("current: no measurement at the start (the estimate starts at 0)")
    layout = control_layout(scenario.vehicle)
    lag_size = len(layout.lag_names)
    outputs = onboard.reference.outputs
    tracked = outputs.index(("x", "y", "z", "psi"))
    t, fault_s, last_current_t = 0.0, 0.0, 0.0
    if not inputs.rod_tip:
        warnings.add("rod_tip: no contact topic (docking cannot be seen)")
    while True:
        t_ns = m.nanoseconds(t)
        rod = inputs.rod_tip.get(t_ns + feed.ns0, np.full(3, math.nan))
        stage = onboard.decide(t, rod, fault_s)
        row: dict[str, Any] = {"t": t, "phase": machine.phase.value, "stage": stage.value}
        if stage in TERMINAL_STAGES or t_ns >= feed.end_ns:
            result.rows.append(_finish(row, onboard, t))
            break
        if controller is not None:
            controller.set_phase(machine.phase)
        spec = grid[machine.phase] if controller is None else controller.next_spec
        reference, ship = onboard.plan(t, spec)
        first = (math.nan,) * 4 if ship is None else ship[_SHIP]
        row.update(zip(("est_ms_x", "est_ms_y", "est_ms_z", "est_ms_psi"), first, strict=True))
        track = reference.pose[tracked, 0]
        row.update(zip(("trk_x", "trk_y", "trk_z", "trk_psi"), track, strict=True))
        if controller is not None:
            current = None if onboard.current is None else onboard.current.estimate
            lag = inputs.rpm_feedback.get(t_ns + feed.ns0)  # None: the controller's estimate
            if lag is not None and lag.shape != (lag_size,):
                size = f"{lag.size} values, expected {lag_size}"
                warnings.add("rpm feedback of {} (the controller's estimate used)", size)
                lag = None
            measurement = Measurement.from_navigation(onboard.own, layout, lag, current)
            command = controller.step(measurement, reference)
            row.update(zip(layout.input_names, command.tau_end.tolist(), strict=True))
            row["solver_ok"] = ok = command.ok
        else:
            ok = inputs.solver_ok.get(t_ns + feed.ns0, True)
        result.rows.append(_finish(row, onboard, t))
        fault_s = 0.0 if ok else fault_s + spec.dt
        ticks = sensor_ticks(spec.dt, cfg.simulation.sensor_tick_s)
        times = t + (np.arange(ticks) + 1) * spec.dt / ticks
        on_grid = {m.nanoseconds(x): x for x in times.tolist()}
        until = max(m.nanoseconds(t + spec.dt), max(on_grid))
        for ns, nav, fixes in feed.period(until):
            at = on_grid.get(ns, m.seconds(ns))
            own = onboard.own if nav is None else nav
            readings = [_reading(f, at, own, scenario, inputs, feed.ns0) for f in fixes]
            used = (
                onboard.fuse(readings) if nav is None
                else onboard.sense(SensorTick(at, nav, tuple(readings)))
            )  # fmt: skip
            for fix, reading, ok_fix in zip(fixes, readings, used, strict=True):
                rel = reading.fix.rel_pos
                result.fixes.append({
                    "t": reading.fix.t, "measured_t": reading.fix.time_measured,
                    "source": fix.source.value, "used": ok_fix,
                    "x": float(rel[0]), "y": float(rel[1]), "z": float(rel[2]),
                    "heading": fix.heading_rad,
                })  # fmt: skip
        for ns, measured in feed.currents(until):
            at = on_grid.get(ns, m.seconds(ns))
            onboard.measure_current(measured, at - last_current_t)
            last_current_t = at
        t += spec.dt
    result.warnings = dict(warnings)
    result.events = [{"t": e.t, "kind": e.kind, **e.detail} for e in machine.events]
    result.estimator = tracker.counts()
    result.final_stage = machine.stage.value
    return result


REPLAY_TOPICS = {
    "/replay/mothership/estimate": "geometry_msgs/msg/PoseStamped",
    "/replay/reference": "geometry_msgs/msg/PoseStamped",
    "/replay/mission/stage": "std_msgs/msg/String",
    "/replay/usbl/fix": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/replay/usbl/fix_rejected": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/replay/camera/fix": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/replay/camera/fix_rejected": "geometry_msgs/msg/PoseWithCovarianceStamped",
}


def write_replay_log(path, result: ReplayResult) -> None:
    """replay.mcap: per decision the predicted ship (est_ms_*) and the tracked reference
    (trk_*) in `earth`, the stage when it changes, and every fix on its used or rejected
    topic (`uuv_ned`, stamp: measurement time), on the original's clock (t = 0 at its
    first navigation's log time, `ReplayResult.start_ns`): beside the original in a viewer."""
    from mcap.writer import Writer

    from uuv_casadi.fieldlog.writer import declare

    with open(path, "wb") as file:
        writer = Writer(file)
        writer.start(profile="ros2", library="uuv_casadi replay")
        channels, encoders = declare(writer, REPLAY_TOPICS)

        def write(topic: str, ns: int, message: dict) -> None:
            data = encoders[REPLAY_TOPICS[topic]](message)
            writer.add_message(channels[topic], ns, data, ns)

        stage = None
        for row in result.rows:
            ns = result.start_ns + m.nanoseconds(row["t"])
            if row["stage"] != stage:
                stage = row["stage"]
                write("/replay/mission/stage", ns, {"data": stage})
            for topic, prefix in (("/replay/mothership/estimate", "est_ms"),
                                  ("/replay/reference", "trk")):  # fmt: skip
                x, y, z, psi = (row[f"{prefix}_{k}"] for k in ("x", "y", "z", "psi"))
                if math.isfinite(x):
                    pose = m.pose((x, y, z, 0.0, 0.0, psi))
                    write(topic, ns, {"header": m.header(ns, "earth"), "pose": pose})
        for fix in result.fixes:
            sensor = "usbl" if fix["source"] == FixSource.USBL.value else "camera"
            topic = f"/replay/{sensor}/fix" + ("" if fix["used"] else "_rejected")
            pose = m.pose((fix["x"], fix["y"], fix["z"], 0.0, 0.0, fix["heading"]))
            message = {
                "header": m.header(result.start_ns + m.nanoseconds(fix["measured_t"]), "uuv_ned"),
                "pose": {"pose": pose, "covariance": [0.0] * 36},
            }
            write(topic, result.start_ns + m.nanoseconds(fix["t"]), message)
        writer.finish()


def _finish(row: dict[str, Any], onboard, t: float) -> dict[str, Any]:
    for name in COLUMNS:
        row.setdefault(name, math.nan)
    tracker = onboard.tracker
    row["optical_confidence"] = tracker.optical_confidence(t)
    row["time_since_fix_s"] = tracker.time_since_fix(t)
    if onboard.current is not None:
        row["current_n"], row["current_e"] = onboard.current.estimate[:2]
    return row


def _reading(
    fix: RecordedFix, at: float, own: np.ndarray, scenario: Scenario, inputs: Inputs, ns0: int
) -> FixReading:
    """A logged fix as the sensor delivered it: its exact times and confidence from its
    detail when logged, else from its stamps (confidence 1); the noise as stated, else the
    scenario's sensor model; an absolute fix made relative with own navigation."""
    detail = inputs.details.get((fix.source, fix.ns))
    if detail is not None:
        delivered, measured, confidence = detail
    else:
        delivered, measured, confidence = at, m.seconds(fix.stamp_ns - ns0), 1.0
    rel = fix.position_m - own[NAVIGATION.eta][:3] if fix.absolute else fix.position_m
    sensors = scenario.settings.sensors
    sigma: float | np.ndarray
    if np.isfinite(fix.sigma_m).all():
        sigma = fix.sigma_m[0] if (fix.sigma_m == fix.sigma_m[0]).all() else fix.sigma_m
    elif fix.source is FixSource.USBL:
        sigma = sensors.usbl.sigma_m(float(np.linalg.norm(rel)))
    else:
        sigma = sensors.optical.noise_m
    if fix.source is FixSource.USBL:
        relative = RelativeFix(
            delivered, fix.source, rel, None, confidence,
            measured_t=None if measured == delivered else measured, ship_heading=fix.heading_rad,
        )  # fmt: skip
    else:
        heading = wrap_angle(fix.heading_rad - float(own[NAVIGATION["psi"]]))
        relative = RelativeFix(delivered, fix.source, rel, heading, confidence)
    return FixReading(relative, sigma)
