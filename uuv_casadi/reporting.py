"""`uuv-casadi run` and `compare`: fly the mission, stream results to a folder, plot.

Written to the output folder: timeseries.csv (streamed row by row, so an interrupted run
leaves a readable file), run.mcap (the run in ROS 2 messages, with the `[mcap]` extra),
events.json, metrics.json and the PNG figures. `replay_to_dir` writes a replay's files.
"""

from __future__ import annotations

import csv
import json
import math
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.fieldlog.reader import read_inputs
from uuv_casadi.fieldlog.recorder import McapRecorder, mcap_available
from uuv_casadi.fieldlog.replay import COLUMNS as REPLAY_COLUMNS
from uuv_casadi.fieldlog.replay import ReplayResult, replay, write_replay_log
from uuv_casadi.fieldlog.topics import TopicMap
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.metrics.docking import (
    attitude_metrics,
    compute_metrics,
    saturation_metrics,
    solver_failure_metrics,
    write_metrics,
)
from uuv_casadi.mission.state_machine import FailureCause
from uuv_casadi.mission.thruster_health import remaining_allocation
from uuv_casadi.model.thrusters import control_layout, thrust_allocation
from uuv_casadi.plots.replay_figure import plot_replay
from uuv_casadi.plots.run import (
    outcome_of,
    plot_comparison,
    plot_run,
    thrust_limits_of,
    thruster_roles,
)
from uuv_casadi.plots.style import table_number
from uuv_casadi.progress import SimulatedTimeBar, Stages
from uuv_casadi.safe_files import output_folder
from uuv_casadi.scenario import Scenario
from uuv_casadi.scenario.plant_truth import plant_record
from uuv_casadi.scenario.resolved import flies_the_paper_vehicle
from uuv_casadi.simulation.faults import fault_record
from uuv_casadi.simulation.log import MissionResult, plain, thruster_columns, vehicle_columns
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

METRIC_ROWS = (
    ("terminal error x [m]", ("terminal_error", "x_m")),
    ("terminal error y [m]", ("terminal_error", "y_m")),
    ("terminal error psi [deg]", ("terminal_error", "psi_deg")),
    ("overshoot y [m]", ("overshoot", "y_m")),
    ("overshoot psi [deg]", ("overshoot", "psi_deg")),
    ("overshoot past target y [m]", ("overshoot_past_target", "y_m")),
    ("overshoot past target psi [deg]", ("overshoot_past_target", "psi_deg")),
    ("convergence x [s]", ("convergence_time_s", "x")),
    ("convergence y [s]", ("convergence_time_s", "y")),
    ("convergence z [s]", ("convergence_time_s", "z")),
    ("convergence psi [s]", ("convergence_time_s", "psi")),
    ("docking time [s]", ("docking_time_s",)),
    ("phase switch [s]", ("phase_switch_time_s",)),
    ("max abs roll after 10 s [deg]", ("attitude", "roll", "max_deg")),
    ("max abs pitch after 10 s [deg]", ("attitude", "pitch", "max_deg")),
    ("solve time median [ms]", ("solve_time_ms", "median")),
    ("solve time p99 [ms]", ("solve_time_ms", "p99")),
    ("round trip median [ms]", ("round_trip_ms", "median")),  # out-of-process controllers
    ("round trip p99 [ms]", ("round_trip_ms", "p99")),
    ("wall time [s]", ("wall_time_s",)),
)
PAPER_NEW_MPC = {  # docs/paper.md §9, Table 2, "new MPC"
    "terminal error x [m]": 0.30,
    "terminal error y [m]": 0.12,
    "terminal error psi [deg]": 0.2,
    "overshoot y [m]": 0.41,
    "overshoot psi [deg]": 7.3,
    "convergence x [s]": 40,
    "convergence y [s]": 83,
    "convergence z [s]": 60,
    "convergence psi [s]": 80,
}


class _CsvStream:
    """timeseries.csv, one row per control step, flushed every few rows."""

    def __init__(self, path: Path, fieldnames: tuple[str, ...]) -> None:
        self._file = path.open("w", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=fieldnames)
        self._writer.writeheader()
        self._rows = 0

    def __call__(self, row: dict) -> None:
        self._writer.writerow({k: _fmt(v) for k, v in row.items()})
        self._rows += 1
        if self._rows % 200 == 0:
            self._file.flush()

    def close(self) -> None:
        self._file.close()


def _fmt(value: Any) -> Any:
    if isinstance(value, float):
        return f"{value:.9g}"
    return value


def _limit(scenario: Scenario, key: str) -> float | None:
    """The strictest of the phases' soft attitude limits [deg] (None: no phase has one)."""
    values = [getattr(p.constraints, key, None) for p in scenario.mpc.phases.values()]
    values = [v for v in values if v is not None]
    return min(values) if values else None


def mission_metrics(scenario: Scenario, result: MissionResult) -> dict[str, Any]:
    """metrics.json: the Table-2 metrics plus output-constraint and estimator figures."""
    ts = result.timeseries()
    if not ts:
        empty = {"success": False, "failure_cause": result.failure_cause, "steps": 0}
        return {**empty, "error": result.error} if result.error else empty
    metrics = compute_metrics(
        ts,
        success=result.success,
        failure_cause=result.failure_cause,
        docking_time_s=result.docking_time_s,
        phase_switch_time_s=result.phase_switch_time_s,
        wall_time_s=result.wall_time_s,
        bands=scenario.settings.metrics,
    )
    pitch_max = math.radians(scenario.mpc.phases[Phase.SHORT].constraints.pitch_max_deg or 90.0)
    metrics["output_constraint_violation"] = {
        "depth_m": _finite_max(ts["depth_violation_m"]),
        "pitch_deg": _finite_max(np.degrees(np.maximum(0.0, np.abs(ts["theta"]) - pitch_max))),
        "max_slack": _finite_max(ts["slack"]),
    }
    limits = {"roll": _limit(scenario, "roll_max_deg"), "pitch": _limit(scenario, "pitch_max_deg")}
    metrics["attitude"] = attitude_metrics(ts, limits)
    metrics["saturation"] = thruster_saturation(scenario, ts, result.events)
    metrics["controller"] = result.controller
    metrics["seed"] = result.seed
    metrics["solver_failures"] = int(result.solver_failures)
    metrics |= solver_failure_metrics(result.events)
    metrics["estimator"] = result.estimator
    declared = [  # the onboard detector's declarations (`mission.thruster_health`), if any
        {"unit": e["unit"], "t_s": e["t"], "diagnosis": e["diagnosis"]}
        for e in result.events
        if e.get("kind") == "thruster_failed"
    ]
    if declared:
        metrics["thrusters_declared"] = declared
    metrics["steps"] = len(result.rows)
    metrics["simulated_s"] = float(ts["t"][-1])
    metrics["interrupted"] = result.interrupted
    if result.error:
        metrics["error"] = result.error
    return metrics


def thruster_saturation(
    scenario: Scenario, ts: dict[str, np.ndarray], events: Sequence[dict[str, Any]] = ()
) -> dict[str, Any] | None:
    """metrics.json's ``saturation`` (`saturation_metrics`) of a run's timeseries: the
    commanded thrust is the logged command (``tau_*``) allocated to the units as the
    simulation allocates it (from each ``thruster_failed`` event's tick on, over the units
    left: `thruster_health.remaining_allocation`), the delivered thrust the thrust columns
    (the vehicle's unit names). None without those columns."""
    vehicle = scenario.vehicle
    names = thruster_columns(vehicle, str(scenario.vehicle_path))
    inputs = control_layout(vehicle).input_names
    if any(n not in ts for n in (*inputs, *names)):
        return None
    t = np.asarray(ts["t"], dtype=float)
    tau = np.column_stack([np.asarray(ts[n], dtype=float) for n in inputs])
    commanded = tau @ thrust_allocation(vehicle).T
    units = [unit.name for unit in vehicle.thrusters.units]
    alive = np.ones(len(units), dtype=bool)
    for event in sorted(events, key=lambda e: float(e.get("t", 0.0))):
        if event.get("kind") == "thruster_failed" and event.get("unit") in units:
            alive[units.index(event["unit"])] = False
            after = t >= float(event["t"]) - 1e-9
            commanded[after] = tau[after] @ remaining_allocation(vehicle, alive).T
    delivered = np.column_stack([np.asarray(ts[n], dtype=float) for n in names])
    thrusters = vehicle.thrusters
    return saturation_metrics(t, commanded, delivered, thrusters.lower_N, thrusters.upper_N, names)


def _finite_max(values: np.ndarray) -> float | None:
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    return float(finite.max()) if finite.size else None


def run_to_dir(
    scenario: Scenario,
    kind: ControllerKind,
    out_dir: Path,
    seed: int | None = None,
    progress: bool = True,
    plots: bool = True,
    record: bool = True,
    start_ns: int = 0,
) -> tuple[MissionResult, dict[str, Any]]:
    """Fly one mission and write its files into out_dir (with `record`, run.mcap too,
    when the `[mcap]` extra is installed; said once per process when it is not; its
    stamps from `start_ns` [ns since 1970-01-01 UTC], `fieldlog.messages.start_time_ns`)."""
    kind = ControllerKind(kind)
    duration = scenario.settings.simulation.duration_s
    fieldnames = vehicle_columns(scenario.vehicle, str(scenario.vehicle_path))
    bar = None  # shown once the folder is made: a refused --out is one line

    def advance(t: float) -> None:
        if bar is not None:
            bar.advance(t)

    stream = recorder = controller = None
    try:
        with _interrupts_held():  # the folder, its CSV and run.mcap's writer: all or none
            output_folder(out_dir)  # made, or one line naming why not (exit 2)
            stream = _CsvStream(out_dir / "timeseries.csv", fieldnames)
            recorder = _recorder(scenario, kind, out_dir, seed, start_ns) if record else None
        bar = SimulatedTimeBar(duration, kind.value, progress)  # from the first step: no build
        if progress:
            print(f"{kind.value}: building the controller ...", file=sys.stderr, flush=True)
        controller = build_controller(scenario, kind)  # the log's writer starts meanwhile
        result = run_mission(scenario, controller, kind, seed, stream, advance, recorder)
    except KeyboardInterrupt:  # before the first step (building, compiling, starting)
        if stream is None:  # before the folder: nothing written
            raise
        result = _not_flown(scenario, kind, seed)
    finally:
        if stream is not None:
            stream.close()
        if recorder is not None:
            recorder.close()
        if bar is not None:
            bar.close()
        if controller is not None:
            controller.close()
    metrics = mission_metrics(scenario, result)
    metrics["plant"] = plant_record(scenario)  # "nominal", or what was flown instead
    if scenario.settings.faults:  # what fired, when (`simulation.faults`)
        metrics["faults"] = fault_record(scenario.settings.faults, result.events)
    if recorder is not None and recorder.error:  # the run stands; its log is incomplete
        metrics["mcap_error"] = recorder.error
        print(f"note: run.mcap is incomplete: {recorder.error}", file=sys.stderr)
    if controller is not None and controller.runtime_bytes is not None:
        metrics["runtime_state_bytes"] = controller.runtime_bytes
    if controller is not None and controller.target is not None:
        metrics["target"] = controller.target
    round_trips = () if controller is None else controller.round_trip_ms
    if len(round_trips):  # beside the solve time: what the link to the controller costs
        trips = np.asarray(round_trips)
        metrics["round_trip_ms"] = {
            "median": float(np.median(trips)), "p99": float(np.percentile(trips, 99)),
            "steps": int(trips.size),
        }  # fmt: skip
    (out_dir / "events.json").write_text(json.dumps(result.events, indent=2) + "\n")
    write_metrics(out_dir / "metrics.json", metrics)
    if plots and result.rows:
        plot_run_figures(scenario, kind, result.timeseries(), metrics, out_dir)
    return result, metrics


def plot_run_figures(
    scenario: Scenario,
    kind: ControllerKind,
    ts: dict[str, np.ndarray],
    metrics: dict[str, Any],
    out_dir: Path,
) -> None:
    """A run's figures into out_dir, as `run` draws them, from its timeseries `ts` and its
    `metrics` (the end's cause; {} for a run still flying: no end marked)."""
    pil = ControllerKind(kind) is ControllerKind.PIL  # solve_ms: the board's 1 ns/instr.
    plot_run(
        ts,
        out_dir,
        thrust_limits_of(scenario.vehicle.thrusters),
        tolerance_m=scenario.settings.mission.success_xy_m,  # the docking criterion
        attitude_limits_deg={
            "phi": _limit(scenario, "roll_max_deg"),
            "theta": _limit(scenario, "pitch_max_deg"),
        },
        outcome=outcome_of(ts, metrics.get("failure_cause"), metrics.get("success"))
        if metrics
        else None,
        thruster_roles=thruster_roles(scenario.vehicle.thrusters),
        periods_s={p.value: spec.dt for p, spec in scenario.mpc.phases.items()},
        board_clock_hz=scenario.settings.target.clock_hz if pil else None,
    )


def read_timeseries(path: Path) -> dict[str, np.ndarray]:
    """A run's timeseries.csv as columns: numbers as floats (empty cells NaN), text columns
    (phase, stage, ...) as strings; a last line cut mid-write (a run still flying) left out."""
    with Path(path).open(newline="") as file:
        lines = [line for line in file.read().splitlines(keepends=True) if line.endswith("\n")]
    rows = list(csv.reader(lines))
    header, body = rows[0], [r for r in rows[1:] if len(r) == len(rows[0])]
    columns: dict[str, np.ndarray] = {}
    for k, name in enumerate(header):
        cells = [r[k] for r in body]
        try:
            columns[name] = np.array([float(c) if c else np.nan for c in cells])
        except ValueError:
            columns[name] = np.array(cells, dtype=str)
    return columns


@contextmanager
def _interrupts_held() -> Iterator[None]:
    """Ctrl-C held back for the block, then delivered (in the main thread; elsewhere a
    no-op): the output folder never appears without its CSV and run.mcap's writer."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: held.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if held and callable(previous):
            previous(signal.SIGINT, None)


def _not_flown(scenario: Scenario, kind: ControllerKind, seed: int | None) -> MissionResult:
    """The result of a run interrupted before its first step: no rows, cause interrupted."""
    seed = scenario.settings.simulation.seed if seed is None else seed
    return MissionResult(
        controller=kind.value, seed=seed, failure_cause=FailureCause.INTERRUPTED,
        interrupted=True,
    )  # fmt: skip


_said_no_mcap = []


def _recorder(
    scenario: Scenario, kind: ControllerKind, out_dir: Path, seed: int | None, start_ns: int = 0
) -> McapRecorder | None:
    if not mcap_available():
        if not _said_no_mcap:
            _said_no_mcap.append(True)
            print(
                "note: run.mcap skipped (install the extra: pip install 'uuv_casadi[mcap]')",
                file=sys.stderr,
            )
        return None
    seed = scenario.settings.simulation.seed if seed is None else seed
    return McapRecorder(out_dir / "run.mcap", scenario, kind.value, seed, start_ns=start_ns)


def replay_to_dir(
    log: Path,
    scenario: Scenario,
    out_dir: Path,
    topic_map: TopicMap | None = None,
    kind: ControllerKind | None = None,
    progress: bool = False,
) -> ReplayResult:
    """Replay `log` through `scenario`'s vehicle software into out_dir: replay.csv (per
    decision; with a controller `kind`, also the commands it would have given), fixes.csv
    (each fix, used or not), events.json (the stage decisions), estimator.json (counts,
    NIS consistency, the reader's warnings, topics not replayed), replay.png, replay.mcap.
    `progress`: a line per stage on stderr."""
    stage = Stages("replay", progress)
    stage(f"reading {log}")
    inputs = read_inputs(log, topic_map)
    if kind is not None:
        stage(f"building {ControllerKind(kind).value}")
    controller = None if kind is None else build_controller(scenario, ControllerKind(kind))
    try:
        stage(f"replaying {len(inputs.navigation)} navigation messages, {len(inputs.fixes)} fixes")
        result = replay(inputs, scenario, controller)
    finally:
        if controller is not None:
            controller.close()
    out_dir.mkdir(parents=True, exist_ok=True)
    columns = [*REPLAY_COLUMNS, *(k for k in result.rows[0] if k not in REPLAY_COLUMNS)]
    fix_columns = ("t", "measured_t", "source", "used", "x", "y", "z", "heading")
    for name, rows, fields in (
        ("replay.csv", result.rows, columns),
        ("fixes.csv", result.fixes, fix_columns),
    ):
        with (out_dir / name).open("w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=fields, restval="")
            writer.writeheader()
            writer.writerows({k: _fmt_exact(v) for k, v in row.items()} for row in rows)
    events = [{k: plain(v) for k, v in e.items()} for e in result.events]
    (out_dir / "events.json").write_text(json.dumps(events, indent=2) + "\n")
    summary = {
        "final_stage": result.final_stage, "decisions": len(result.rows),
        "estimator": result.estimator, "warnings": result.warnings,
        "not_replayed": inputs.not_replayed,
    }  # fmt: skip
    (out_dir / "estimator.json").write_text(json.dumps(summary, indent=2) + "\n")
    stage("drawing replay.png, writing replay.mcap")
    plot_replay(result.rows, result.fixes, out_dir, _recorded_estimate(inputs))
    write_replay_log(out_dir / "replay.mcap", result)
    stage.done()
    return result


def _recorded_estimate(inputs) -> dict[str, np.ndarray] | None:
    """The log's own ship estimate (`Inputs.ship_estimate`) on the replay's clock (t = 0 at
    the first navigation message) as replay.png draws it; None if the log has none."""
    if not inputs.ship_estimate or not inputs.navigation:
        return None
    ns0 = inputs.navigation[0][0]
    stamps = np.array([ns for ns, _ in inputs.ship_estimate], dtype=np.int64)
    xyz = np.array([p for _, p in inputs.ship_estimate], dtype=float)
    t = (stamps - ns0) * 1e-9
    return {"t": t, "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}


def _fmt_exact(value: Any) -> Any:
    return repr(float(value)) if isinstance(value, float) else value


def _lookup(metrics: dict, path: tuple[str, ...]) -> Any:
    value: Any = metrics
    for key in path:
        value = value.get(key) if isinstance(value, dict) else None
    return value


def _grid_decimals(path: tuple[str, ...]) -> int | None:
    """Decimals a metric carries when it is a time on the run's grid (its steps are 0.05 s
    multiples: 2), else None (significant digits)."""
    grid = ("convergence_time_s", "docking_time_s", "phase_switch_time_s")
    return 2 if path[0] in grid else None


def comparison_table(all_metrics: dict[str, dict[str, Any]], paper_reference: bool = True) -> str:
    """A Table-2-style Markdown table, with the paper's "new MPC" column for reference when
    `paper_reference` (a run of the paper's vehicle: its figures belong to no other)."""
    names = list(all_metrics)
    extra = ["paper new MPC"] if paper_reference else []
    lines = [
        "| " + " | ".join(["metric", *names, *extra]) + " |",
        "| --- |" + " --- |" * (len(names) + len(extra)),
    ]
    docked = ["yes" if m.get("success") else f"no ({m.get('failure_cause')})"
              for m in all_metrics.values()]  # fmt: skip
    lines.append(
        "| " + " | ".join(["docked", *docked, *(["yes"] if paper_reference else [])]) + " |"
    )
    for label, path in METRIC_ROWS:
        cells = []
        for m in all_metrics.values():
            cells.append(table_number(_lookup(m, path), decimals=_grid_decimals(path)))
        if paper_reference:
            paper = PAPER_NEW_MPC.get(label)
            cells.append("-" if paper is None else str(paper))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def compare_to_dir(
    scenario: Scenario,
    controllers: list[ControllerKind],
    out_dir: Path,
    seed: int | None,
    progress: bool,
    start_ns: int = 0,
) -> dict[str, dict[str, Any]]:
    """Run each controller on the same seed into out_dir/<name>/ (each log stamped from
    `start_ns`, as `run_to_dir`), then the comparison."""
    all_metrics, series, outcomes = {}, {}, {}
    for kind in controllers:
        name = ControllerKind(kind).value
        result, metrics = run_to_dir(
            scenario, kind, out_dir / name, seed, progress, start_ns=start_ns
        )
        all_metrics[name] = metrics
        if result.rows:
            series[name] = result.timeseries()
            outcomes[name] = outcome_of(
                series[name], metrics.get("failure_cause"), metrics.get("success")
            )
    (out_dir / "comparison.json").write_text(json.dumps(all_metrics, indent=2) + "\n")
    paper_reference = flies_the_paper_vehicle(scenario.vehicle)
    (out_dir / "comparison.md").write_text(comparison_table(all_metrics, paper_reference))
    if series:
        plot_comparison(series, out_dir, outcomes)
    return all_metrics
