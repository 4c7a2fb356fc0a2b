"""`uuv-casadi codegen`'s whole output: the phases, DAQP's sources, the Cortex-M7 firmware
and a top-level README with each phase's memory, the host timing measured on the spot and
the build command of each target (host, aarch64 Linux, Cortex-M7)."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uuv_casadi.codegen.budget import (
    WORK_BYTES_32BIT,
    callgrind_instructions,
    runtime_state_bytes,
)
from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.codegen.controller_export import DAQP_LINKED, write_controller
from uuv_casadi.codegen.example import PureCTiming, make, run_example
from uuv_casadi.codegen.export import (
    ExportedPhase,
    example_inputs,
    export_solvers,
    write_example_input,
)
from uuv_casadi.codegen.firmware import (
    Board,
    Precision,
    cortex_m7_size,
    firmware_phase,
    missing_tools,
    spread,
    write_firmware,
)
from uuv_casadi.codegen.generate import render, work_size_values
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import PhaseSolver
from uuv_casadi.model.params import VehicleParams

#: Calls of each example record when timing the host build.
TIMING_REPS = 200


def step_memory(exported: ExportedPhase, precision: Precision = Precision.DOUBLE) -> dict[str, Any]:
    """The JSON document (`uuv-casadi bench --json`'s ``pure_c`` rows) of a phase's step
    memory: its work-array entries (``sz_arg``, ``sz_res``, ``sz_iw``, ``sz_w``), the bytes
    they take on a 32-bit CPU (``work_bytes``: `WORK_BYTES_32BIT`) and, where
    arm-none-eabi-gcc is installed, the object sizes of the step and of DAQP on the
    Cortex-M7 in the export's precision (``cortex_m7``: `firmware.cortex_m7_size`) and on
    the Cortex-M4F in single precision (``cortex_m4f_single``: the same sources with
    casadi_real float, as a single-precision export compiles them)."""
    sizes = exported.sizes
    doc: dict[str, Any] = {
        **work_size_values(sizes),
        "work_bytes": sizes.bytes(**{**WORK_BYTES_32BIT, "real": precision.real_bytes}),
        "cortex_m7": None,
        "cortex_m4f_single": None,
    }
    folder = exported.folder
    if not missing_tools():
        builds = (
            ("cortex_m7", Board.MPS2_AN500, precision),
            ("cortex_m4f_single", Board.MPS2_AN386, Precision.SINGLE),
        )
        for key, board, built in builds:
            doc[key] = _arm_sizes(folder, board, built)
    return doc


def arm_sizes_key(board: Board) -> str:
    """The `step_memory` entry holding the step's object sizes for `board`'s CPU."""
    return "cortex_m4f_single" if board is Board.MPS2_AN386 else "cortex_m7"


def _arm_sizes(folder: Path, board: Board, precision: Precision) -> dict[str, Any]:
    """The step's and DAQP's object sizes for `board` in `precision` ({"error": ...} if a
    build failed: reported, not fatal, the host figures still stand)."""
    daqp = folder.parent / "daqp"
    step = [p for p in sorted(folder.glob("*.c")) if p.name != "main.c"]
    build = folder / f"arm-{board.value}"
    try:
        arm = {"step": cortex_m7_size(step, [folder, daqp / "include"], build, board, precision)}
        if daqp.is_dir():
            linked = [daqp / "src" / name for name in DAQP_LINKED]
            arm["daqp"] = cortex_m7_size(linked, [daqp / "include"], build, board, precision)
        return arm
    except CodegenError as exc:
        return {"error": str(exc)[:200]}
    finally:
        shutil.rmtree(build, ignore_errors=True)


@dataclass(frozen=True)
class Package:
    out: Path
    phases: dict[Phase, ExportedPhase]
    memory: dict[Phase, dict[str, Any]]
    timing: dict[Phase, PureCTiming | None]
    firmware: Path
    #: Host instructions per step on the example records (callgrind; None: not measured).
    instructions: dict[Phase, float | None] | None = None
    #: sizeof(uuv_controller_state) on the target board's CPU [B] (None: not measured).
    state_bytes: int | None = None

    def measured(
        self, board: Board = Board.MPS2_AN500
    ) -> dict[Phase, tuple[float | None, float | None, int | None]]:
        """Per phase, (instructions per step, step text on `board`'s CPU [B], runtime state
        [B]) as measured, None where not (`codegen.budget.phase_cost`'s measured figures)."""
        out = {}
        for phase in self.phases:
            arm = self.memory[phase].get(arm_sizes_key(board))
            text = arm["step"]["text"] if arm and "step" in arm else None
            out[phase] = ((self.instructions or {}).get(phase), text, self.state_bytes)
        return out


def write_package(
    solvers: dict[Phase, PhaseSolver],
    out: Path,
    config: str,
    keys: dict[Phase, str],
    daqp: Path | None = None,
    measure: bool = True,
    runtime: tuple[VehicleParams, bool] | None = None,
    progress: Callable[[str], None] | None = None,
    board: Board = Board.MPS2_AN500,
    precision: Precision = Precision.DOUBLE,
) -> Package:
    """Write everything under `out`; with `measure`, build each phase for this machine and
    time its example (skipped, and said so in the README, when no compiler is found).
    With `runtime` (the vehicle, whether the model has the lag) also ``out/controller``:
    the C controller runtime and the SIL program's sources. `progress`: told each stage
    as it starts (a line each, `uuv_casadi.progress.Stages`); `board` and `precision`:
    the scenario's ``target:`` (the firmware's board, the export's casadi_real)."""
    say = progress or (lambda _stage: None)
    say(f"exporting {len(solvers)} phases as C (a first export compiles each phase's QP)")
    phases = export_solvers(solvers, out, config, keys, daqp, precision)
    if runtime is not None:
        say("writing the C controller runtime")
        write_controller(out, solvers, *runtime)
    say("writing the example inputs and the Cortex-M7 firmware")
    firmware_phases = []
    for phase, solver in solvers.items():
        records = example_inputs(solver)
        write_example_input(phases[phase].folder, records)
        firmware_phases.append(firmware_phase(solver, phases[phase].sizes, spread(records)))
    firmware = write_firmware(out, firmware_phases, board, precision)
    say("measuring memory (host and, with arm-none-eabi-gcc, Cortex-M7)")
    memory = {phase: step_memory(exported, precision) for phase, exported in phases.items()}
    timing: dict[Phase, PureCTiming | None] = {phase: None for phase in phases}
    counted: dict[Phase, float | None] = {phase: None for phase in phases}
    if measure:
        try:
            for phase, exported in phases.items():
                say(f"building and timing {phase.value} on this machine")
                make(exported.folder)
                records = exported.folder / "example_input.txt"
                symbol = solvers[phase].symbol
                timing[phase] = run_example(exported.folder, symbol, records, TIMING_REPS)
                say(f"counting {phase.value}'s instructions (callgrind, where installed)")
                program = exported.folder / f"{symbol}_example"
                counted[phase] = callgrind_instructions(program, records, timing[phase].records)
        except CodegenError:
            timing = {phase: None for phase in phases}
    state = None if runtime is None else runtime_state_bytes(out, board, precision)
    package = Package(out, phases, memory, timing, firmware, counted, state)
    (out / "README.md").write_text(_readme(package, solvers, config, precision, board))
    return package


def _cortex_cell(arm: dict | None) -> str:
    if arm is None:
        return "(arm-none-eabi-gcc not installed)"
    if "error" in arm:
        return f"(build failed: {arm['error'][:60]})"
    step = arm["step"]
    cell = f"{step['text']} / {step['data']} / {step['bss']}"
    return cell + (f" (+ DAQP text {arm['daqp']['text']})" if "daqp" in arm else "")


def _readme(
    package: Package,
    solvers: dict[Phase, PhaseSolver],
    config: str,
    precision: Precision = Precision.DOUBLE,
    board: Board = Board.MPS2_AN500,
) -> str:
    """The export's README.md (``export_README.md.in``): each phase's memory, the host timing
    (``export_timing.md.in``, or ``export_untimed.md.in`` if it was not measured) and the
    build command of each target (tests/test_cross_targets.py runs them as written)."""
    memory_rows = []
    for phase, mem in package.memory.items():
        spec, sizes = solvers[phase].spec, package.phases[phase].sizes
        memory_rows.append(
            f"| {phase.value} | {spec.dt} | {spec.hold.value.upper()} | {spec.horizon} | "
            f"{spec.moves} | {sizes.w} | {sizes.iw} | {mem['work_bytes']} | "
            f"{_cortex_cell(mem['cortex_m7'])} | {_cortex_cell(mem['cortex_m4f_single'])} |"
        )
    if all(t is not None for t in package.timing.values()):
        rows = [
            f"| {phase.value} | {t.calls} | {t.median_ms:.4f} | {t.p99_ms:.4f} | {t.max_ms:.4f} |"
            for phase, t in package.timing.items()
        ]
        timing = render("export_timing.md.in", {"reps": TIMING_REPS, "rows": "\n".join(rows)})
    else:
        timing = render("export_untimed.md.in", {})
    values = {
        "config": config,
        "precision": precision.value,
        "board_cpu": board.spec.cpu,
        "board_machine": board.spec.machine,
        "real_bytes": precision.real_bytes,
        "memory_rows": "\n".join(memory_rows),
        "timing": timing.rstrip("\n"),  # a fragment: the template ends its line
    }
    return render("export_README.md.in", values)
