"""`uuv-casadi bench`: per-step solve time of every phase and backend on recorded states.

A closed-loop tracking run of the scenario (`uuv_casadi.simulation.tracking`: its vehicle
from its start, under its mean current, after its mother ship, `mission.hover_offset_m`
above the docking point; the paper scenario's is docs/paper.md §8) is recorded once per content
hash; its step-function inputs are then replayed through each backend in this process, on
the same states:
  c       the generated C, compiled and loaded with casadi.external (the default backend)
  casadi  the same Function evaluated by CasADi's virtual machine
  ipopt   the reference formulation (uncondensed, Opti + IPOPT)
and through the exported example program (pure C, no Python call overhead; the fastest of
`PURE_C_RUNS` runs over the recording, every run's median in the JSON).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from uuv_casadi.codegen.budget import budget_lines, phase_cost
from uuv_casadi.codegen.cache import build_root, content_key, file_sha256
from uuv_casadi.codegen.compiled import compiled_solver, solver_key
from uuv_casadi.codegen.example import Iterations, make, run_example
from uuv_casadi.codegen.export import export_solvers, write_example_input
from uuv_casadi.codegen.package import arm_sizes_key, step_memory
from uuv_casadi.controller.mpc import RESIDUAL_TOLERANCE
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.qp import Formulation
from uuv_casadi.formulation.signature import STEP_INPUTS, StepInputs, StepOutputs
from uuv_casadi.formulation.solvers import Execution, PhaseSolver, build_phase_solvers
from uuv_casadi.scenario import Scenario
from uuv_casadi.simulation.tracking import tracking_run

#: The backends `--backend` names: (how the step is formulated, where it runs).
BACKENDS = {
    "c": (Formulation.CONDENSED_QP, Execution.C),
    "casadi": (Formulation.CONDENSED_QP, Execution.CASADI),
    "ipopt": (Formulation.IPOPT_REFERENCE, Execution.CASADI),
}
#: Simulated time of the recording [s] (at most the scenario's `simulation.duration_s`);
#: the `long` phase flies its first half, `short` the second.
RECORD_DURATION_S = 240.0


IPOPT_STEPS = 200  # recorded steps IPOPT is timed on (it takes ~40 ms each)
#: Runs of the exported example over the recording; the fastest run's figures are reported
#: (this VM's slow spells last seconds and would otherwise decide a whole run).
PURE_C_RUNS = 3


def backend_name(solver: PhaseSolver) -> str:
    """The `--backend` name of a solver (its formulation and execution in `BACKENDS`)."""
    pair = (solver.formulation, solver.execution)
    return next(name for name, known in BACKENDS.items() if known == pair)


def machine_info() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "casadi": ca.__version__,
    }


def record_span(scenario: Scenario, duration_s: float = RECORD_DURATION_S) -> tuple[float, float]:
    """(duration, switch time) [s] of the scenario's recording: `duration_s`, at most the
    scenario's simulated time (the span its mother-ship motion is checked over), switching
    from `long` to `short` halfway."""
    duration = min(duration_s, scenario.settings.simulation.duration_s)
    return duration, duration / 2


def recording_key(
    scenario: Scenario, solvers: dict[Phase, PhaseSolver], duration_s: float = RECORD_DURATION_S
) -> str:
    """The content key of the scenario's recording: everything `tracking_run` reads (span,
    start, current, mother-ship motion, offset, plant step, the vehicle and mother-ship
    files' bytes) and the phase solvers that fly it."""
    sim = scenario.settings.simulation
    return content_key(
        "record", record_span(scenario, duration_s), sim.uuv_start, sim.current,
        sim.mothership_motion, sim.plant_step_s, scenario.settings.mission.hover_offset_m,
        file_sha256(scenario.vehicle_path), file_sha256(scenario.mothership_path),
        scenario.mpc.with_lag, *(solver_key(s) for s in solvers.values()),
    )  # fmt: skip


def recorded_inputs(
    scenario: Scenario,
    solvers: dict[Phase, PhaseSolver],
    duration_s: float = RECORD_DURATION_S,
) -> dict[Phase, list[StepInputs]]:
    """Step-function inputs per phase from the scenario's recorded tracking run of
    `duration_s` [s] (`record_span`), cached on disk by `recording_key`."""
    key = recording_key(scenario, solvers, duration_s)
    path = build_root() / f"record-{key}.npz"
    if path.is_file():
        with np.load(path) as data:  # each array decompressed once, then indexed
            arrays = {name: np.array(data[name]) for name in data.files}
        return {
            phase: [
                StepInputs(**{name: arrays[f"{phase.value}_{name}"][k] for name in STEP_INPUTS})
                for k in range(arrays[f"{phase.value}_x"].shape[0])
            ]
            for phase in solvers
        }
    record = tracking_run(scenario, solvers, *record_span(scenario, duration_s))
    per_phase = {p: record.phase_inputs(p) for p in solvers}
    arrays = {
        f"{phase.value}_{name}": np.array(
            [np.asarray(getattr(step, name), dtype=float) for step in steps]
        )
        for phase, steps in per_phase.items()
        for name in STEP_INPUTS
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)
    return per_phase


def _call(solver: PhaseSolver, step: StepInputs) -> StepOutputs | None:
    """The step's outputs; None if the compiled step refused the input or could not solve
    it (a non-zero `StepStatus`, raised as RuntimeError)."""
    try:
        return solver.caller(step)
    except RuntimeError:
        return None


def time_backend(solver: PhaseSolver, steps: list[StepInputs]) -> dict[str, Any]:
    """Per-step wall time [ms] of `solver` over recorded `steps`, QP iterations if known,
    and the steps that failed (refused, or an answer the controllers would not apply)."""
    times, iterations, failures = [], [], 0
    _call(solver, steps[0])  # load / warm the code
    solver.caller.reset()  # the recording's first QP starts cold, as in the mission
    for step in steps:
        t0 = time.perf_counter()
        out = _call(solver, step)
        times.append((time.perf_counter() - t0) * 1e3)
        residual = math.inf if out is None else float(np.ravel(out.residual)[0])
        if out is None or not (np.all(np.isfinite(out.du)) and residual <= RESIDUAL_TOLERANCE):
            failures += 1
        count = solver.caller.iterations
        if count is None:
            try:
                count = solver.function.stats().get("iter_count", -1)
            except RuntimeError:
                count = -1
        if count is not None and count >= 0:
            iterations.append(count)
    t = np.array(times)
    return {
        "phase": solver.phase.value,
        "backend": backend_name(solver),
        "steps": len(steps),
        "median_ms": float(np.median(t)),
        "p90_ms": float(np.percentile(t, 90)),
        "p99_ms": float(np.percentile(t, 99)),
        "max_ms": float(t.max()),
        "mean_iterations": float(np.mean(iterations)) if iterations else None,
        "median_iterations": float(np.median(iterations)) if iterations else None,
        "max_iterations": float(np.max(iterations)) if iterations else None,
        "realtime_margin": float(solver.spec.dt * 1e3 / np.percentile(t, 99)),
        "failures": failures,
    }


def run_bench(
    scenario: Scenario, backends: tuple[str, ...], steps: int | None, progress=None
) -> dict[str, Any]:
    """Run the benchmark; returns the JSON document of `uuv-casadi bench --json`.
    `progress`: told each stage as it starts (`uuv_casadi.progress.Stages`)."""
    say = progress or (lambda _stage: None)
    say("building each phase's QP")
    qp = build_phase_solvers(scenario.vehicle, scenario.mpc)
    say("recording the flight's inputs (cached by content)")
    recorded = recorded_inputs(scenario, qp)
    candidates: dict[str, dict[Phase, PhaseSolver]] = {}
    for name in backends:
        formulation, execution = BACKENDS[name]
        if formulation is Formulation.CONDENSED_QP:
            solvers = qp
        else:
            solvers = build_phase_solvers(scenario.vehicle, scenario.mpc, formulation)
        if execution is Execution.C:
            say(f"compiling the {name} backend (cached after the first build)")
            solvers = {p: compiled_solver(s) for p, s in solvers.items()}
        candidates[name] = solvers
    results = []
    for phase, phase_steps in recorded.items():
        n = len(phase_steps) if steps is None else min(steps, len(phase_steps))
        for backend, solvers in candidates.items():
            slow = solvers[phase].formulation is not Formulation.CONDENSED_QP  # IPOPT
            use = phase_steps[: min(n, IPOPT_STEPS)] if slow else phase_steps[:n]
            say(f"timing {phase.value}/{backend} on {len(use)} steps")
            results.append(time_backend(solvers[phase], use))
    by_phase_c = {r["phase"]: r["median_ms"] for r in results if r["backend"] == "c"}
    for r in results:
        base = by_phase_c.get(r["phase"])
        r["ratio_to_c"] = r["median_ms"] / base if base else None
    pure_c = []
    if "c" in backends:
        keys = {phase: solver_key(solver) for phase, solver in qp.items()}
        root = build_root() / f"bench-{content_key(keys)}"
        exported = export_solvers(qp, root, str(scenario.path), keys)
        for phase, solver in qp.items():
            folder = exported[phase].folder
            n = len(recorded[phase]) if steps is None else min(steps, len(recorded[phase]))
            records = write_example_input(folder, recorded[phase][:n], "records.txt")
            say(f"building and timing the pure-C {phase.value} example")
            make(folder)
            runs = [run_example(folder, solver.symbol, records) for _ in range(PURE_C_RUNS)]
            colds = [
                run_example(folder, solver.symbol, records, cold=True) for _ in range(PURE_C_RUNS)
            ]
            timing = min(runs, key=lambda t: t.median_ms)
            cold = min(colds, key=lambda t: t.median_ms)
            pure_c.append(
                {
                    "phase": phase.value,
                    "run_medians_ms": [t.median_ms for t in runs],
                    "median_ms": timing.median_ms,
                    "p99_ms": timing.p99_ms,
                    "max_ms": timing.max_ms,
                    "cold_median_ms": cold.median_ms,
                    "cold_p99_ms": cold.p99_ms,
                    "steps": timing.calls,
                    "iterations": {
                        "warm": _iterations_doc(timing.iterations),
                        "cold": _iterations_doc(cold.iterations),
                    },
                    **step_memory(exported[phase]),
                }
            )
    budget = _budget(scenario, qp, pure_c)
    return {"machine": machine_info(), "results": results, "pure_c": pure_c, "budget": budget}


def _budget(
    scenario: Scenario, solvers: dict[Phase, PhaseSolver], pure_c: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """Each phase's step against the scenario's `target:` (`codegen.budget`): instructions
    estimated (bench runs no callgrind), the target CPU's text measured where the pure-C rows
    have it, else estimated; the line `format_table` prints and the figures over budget."""
    key = arm_sizes_key(scenario.settings.target.board)
    text = {r["phase"]: r[key]["step"]["text"] for r in pure_c if r.get(key) and "step" in r[key]}
    rows = []
    for phase, solver in solvers.items():
        target = scenario.settings.target
        cost = phase_cost(
            solver, None, text.get(phase.value), precision=target.precision, board=target.board
        )
        line, over = budget_lines(cost, scenario.settings.target)
        rows.append(
            {
                "phase": phase.value,
                "instructions": None if cost.instructions is None else cost.instructions.value,
                "text_bytes": None if cost.text is None else cost.text.value,
                "work_bytes": cost.ram.value,
                "line": line,
                "over": over,
            }
        )
    return rows


def _iterations_doc(iterations: Iterations | None) -> dict[str, Any] | None:
    """The JSON of an example run's DAQP iterations (None: the step does not report them)."""
    return None if iterations is None else dataclasses.asdict(iterations)


def format_table(doc: dict[str, Any]) -> str:
    info = doc["machine"]
    lines = [
        f"machine: {info['cpu']} ({info['cores']} cores), casadi {info['casadi']}",
        f"{'phase':6} {'backend':7} {'steps':>5} {'median':>8} {'p90':>8} {'p99':>8} {'max':>8} "
        f"{'iter':>5} {'dt/p99':>7} {'x c':>7} {'fail':>5}   [ms]",
    ]
    for r in doc["results"]:
        it = "-" if r["mean_iterations"] is None else f"{r['mean_iterations']:.1f}"
        ratio = "-" if r["ratio_to_c"] is None else f"{r['ratio_to_c']:.1f}"
        lines.append(
            f"{r['phase']:6} {r['backend']:7} {r['steps']:5d} {r['median_ms']:8.3f} "
            f"{r['p90_ms']:8.3f} {r['p99_ms']:8.3f} {r['max_ms']:8.3f} {it:>5} "
            f"{r['realtime_margin']:7.0f} {ratio:>7} {r['failures']:5d}"
        )
    for r in doc["pure_c"]:
        lines.append(
            f"{r['phase']:6} {'pure C':7} {r['steps']:5d} {r['median_ms']:8.3f} {'':>8} "
            f"{r['p99_ms']:8.3f} {r['max_ms']:8.3f}   (exported example program, no Python)"
        )
    for r in doc["pure_c"]:
        warm, cold = r["iterations"]["warm"], r["iterations"]["cold"]
        if warm and cold:
            lines.append(
                f"{r['phase']:6} DAQP iterations per step: warm median {warm['median']:g} / "
                f"max {warm['max']:g} ({warm['fallback']} fallbacks), cold median "
                f"{cold['median']:g} / max {cold['max']:g}; pure C cold median "
                f"{r['cold_median_ms']:.3f} ms"
            )
    for r in doc["pure_c"]:
        arm, step = r.get("cortex_m7"), ""
        if arm and "error" in arm:
            step = f"; Cortex-M7 build failed: {arm['error'][:80]}"
        elif arm:
            code = arm["step"]
            step = f"; Cortex-M7 step text/data/bss {code['text']}/{code['data']}/{code['bss']} B"
            step += f", DAQP text {arm['daqp']['text']} B" if "daqp" in arm else ""
        lines.append(
            f"{r['phase']:6} memory: sz_w {r['sz_w']}, sz_iw {r['sz_iw']} entries, "
            f"work arrays {r['work_bytes']} B{step}"
        )
    lines += [r["line"] for r in doc.get("budget", [])]
    return "\n".join(lines)


def write_json(doc: dict[str, Any], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2))
