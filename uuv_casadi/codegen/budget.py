"""A phase's step against a target's budget: instructions per step against the CPU time
the target gives it, code size against its flash, work arrays against its RAM.

`uuv-casadi codegen` measures (valgrind's callgrind on the built example; the Cortex-M7
object's text with arm-none-eabi-size); `check` and `bench` estimate what they do not
build, from CasADi's operation counts of the step's kernels times factors measured
against callgrind and arm-none-eabi-size on the shipped vehicles (`INSTRUCTIONS_PER_OP`,
`TEXT_BYTES_PER_OP`). Host instructions are taken as the target's at one per cycle: the
Cortex-M7 runs the same step in 0.90-0.98x the host's instructions (docs/benchmarks.md),
and its caches and wait states are the target's to add. docs/codegen.md#budget.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.codegen.firmware import Board, Precision, cortex_m7_size, missing_tools
from uuv_casadi.codegen.generate import step_work_sizes
from uuv_casadi.config import require
from uuv_casadi.formulation.compact import CompactKernels
from uuv_casadi.formulation.solvers import PhaseSolver

#: Host instructions (callgrind) per CasADi operation of `step_operations`, and the range
#: over the phases it was measured on: 2026-12-25, the 2-core AMD EPYC VM,
#: `scripts/instruction_counts.py` at `e161438` (the condensing's input response) on
#: configs/paper_docking.yaml (0.589 / 0.631 M), bluerov2_docking.yaml (0.853 / 0.921 M)
#: and scenarios/rexrov2_docking.yaml (0.978 / 1.062 M), warm steps, long / short:
#: 1.74-2.06 instructions an operation (the paper's short phase the highest: its DAQP
#: iterates most). The estimate uses the mean; the range is what the lines print.
INSTRUCTIONS_PER_OP = 1.85
INSTRUCTIONS_PER_OP_RANGE = (1.74, 2.06)
#: Cortex-M7 text (-O2, arm-none-eabi-size) per CasADi operation of `code_operations`, and
#: its range, measured at `e161438` on the paper vehicle (63.5 / 58.5 KB: 2.02 / 2.97 B an
#: operation), the BlueROV2 Heavy (212 / 195 KB: 1.44 / 1.65 B) and the RexROV2 (189 /
#: 174 KB: 1.40 / 1.61 B).
TEXT_BYTES_PER_OP = 2.0
TEXT_BYTES_PER_OP_RANGE = (1.4, 3.0)

#: A 32-bit CPU's casadi_real, casadi_int and pointer [B] (`WorkSizes.bytes`).
WORK_BYTES_32BIT = {"real": 8, "integer": 8, "pointer": 4}

_SUMMARY = re.compile(r"^summary:\s*(\d+)", re.MULTILINE)


#: The default target's name and clock [Hz]: a Cortex-M7's; another board's target must
#: state its own (a budget at the M7's 480 MHz would pass a slower part silently).
DEFAULT_TARGET_NAME = "cortex-m7"
DEFAULT_CLOCK_HZ = 480e6


@dataclass(frozen=True)
class TargetBudget:
    """The computer the step must fit (a scenario's ``target:``; default: a Cortex-M7 at
    480 MHz giving the controller a tenth of each period and 64 KB of RAM and flash).

    name: what the lines call it; clock_hz: its clock [Hz], one instruction per cycle;
    cpu_share: the fraction of a phase's period its step may take (0, 1]; ram_bytes: what
    the C runtime's state (where measured) or else the phase's work arrays (32-bit sizes)
    may take [B]; text_bytes: a phase step's code [B]; precision: the export's and the C
    runtime's casadi_real (`Precision`: ``double``, or ``single`` for a part with a
    single-precision FPU); board: the QEMU board of its firmware and of ``--controller
    pil`` (`Board`: ``mps2-an500``, a Cortex-M7, or ``mps2-an386``, a Cortex-M4F). A
    single-precision target on the Cortex-M7 board is accepted; a double one on the
    Cortex-M4F is refused (its FPU has no double precision: every operation would be
    emulated), and so is a target on another board than the Cortex-M7's that keeps the
    M7's default name or clock.
    """

    name: str = DEFAULT_TARGET_NAME
    clock_hz: float = DEFAULT_CLOCK_HZ
    cpu_share: float = 0.10
    ram_bytes: int = 64 * 1024
    text_bytes: int = 64 * 1024
    precision: Precision = Precision.DOUBLE
    board: Board = Board.MPS2_AN500

    def __post_init__(self) -> None:
        require(
            0 < len(self.name) <= 40 and "\n" not in self.name,
            "name",
            "expected a name of one line, 1-40 characters",
        )
        require(self.clock_hz > 0, "clock_hz", f"expected a clock > 0 Hz, got {self.clock_hz}")
        require(
            0 < self.cpu_share <= 1,
            "cpu_share",
            f"expected a share of the period in (0, 1], got {self.cpu_share}",
        )
        require(self.ram_bytes > 0, "ram_bytes", f"expected bytes > 0, got {self.ram_bytes}")
        require(self.text_bytes > 0, "text_bytes", f"expected bytes > 0, got {self.text_bytes}")
        require(
            self.board.spec.double_fpu or self.precision is Precision.SINGLE,
            "precision",
            f"expected single on {self.board.value} ({self.board.spec.cpu}: its FPU has no "
            f"double precision), got {self.precision.value}",
        )
        m7 = self.board.spec.cpu == "Cortex-M7"
        require(
            m7 or self.name != DEFAULT_TARGET_NAME,
            "name",
            f"expected the {self.board.spec.cpu}'s name on {self.board.value} (the default "
            f"{DEFAULT_TARGET_NAME!r} is the Cortex-M7's), got {self.name!r}",
        )
        require(
            m7 or self.clock_hz != DEFAULT_CLOCK_HZ,
            "clock_hz",
            f"expected the {self.board.spec.cpu} part's clock on {self.board.value} (the "
            f"default {DEFAULT_CLOCK_HZ:g} Hz is the Cortex-M7's), got {self.clock_hz:g}",
        )

    def step_seconds(self, instructions: float) -> float:
        """The step's time on the target [s] at one instruction per cycle."""
        return instructions / self.clock_hz

    def allowed_seconds(self, period_s: float) -> float:
        """The time the step may take in a period of `period_s` [s]."""
        return self.cpu_share * period_s


@dataclass(frozen=True)
class Figure:
    """A number and how it was obtained ("measured, callgrind", "estimated ...")."""

    value: float
    how: str


@dataclass(frozen=True)
class PhaseCost:
    """One phase's step: its period [s], instructions per warm step, text [B] (None: not
    known), work arrays on a 32-bit CPU [B] and the C runtime's whole state (its
    buffers and the largest phase's work arrays, `runtime_state_bytes`; None: not
    measured), which is what the RAM budget holds when known."""

    phase: str
    period_s: float
    instructions: Figure | None
    text: Figure | None
    ram: Figure
    state: Figure | None = None


def operation_count(function: ca.Function, per_call: bool = True) -> int:
    """CasADi operations of one call of `function`: an SX Function's algorithm length, an
    MX Function's operations with each call counted as the called Function's, a Map's
    mapped Function's times its count (`per_call`; else once: the code of a serial Map
    is a loop over one body), any other Function's SX expansion's."""
    if function.is_a("SXFunction"):
        return int(function.n_instructions())
    if function.is_a("Map"):
        info = function.info()
        return operation_count(info["f"], per_call) * (int(info["n"]) if per_call else 1)
    if not function.is_a("MXFunction"):
        return operation_count(function.expand(), per_call)
    total = 0
    for k in range(function.n_instructions()):
        if function.instruction_id(k) == ca.OP_CALL:
            total += operation_count(function.instruction_MX(k).which_function(), per_call)
        else:
            total += 1
    return total


def _constrained_steps(kernels: CompactKernels) -> int:
    """Prediction steps j with soft rows: (Np - 1 - j) % stride == 0 (the C step's test)."""
    return (kernels.horizon - 1) // kernels.stride + 1 if kernels.rows_per_step else 0


def step_operations(kernels: CompactKernels) -> int:
    """CasADi operations of one compact step (`formulation.compact`, the loops of
    ``qp_data.c.in``): each kernel's count times its calls per step, plus the C loops'
    factor and inverse of the Hessian (~N_z^3 operations). DAQP's iterations are not
    counted: the calibrated factor carries them."""
    k, ops = kernels, operation_count
    per_step = (
        (ops(k.input_response) if k.output_row is None else k.p * ops(k.output_row))
        + ops(k.free_response) + ops(k.same_lag)
        + (k.moves - 1) * ops(k.lag) + k.moves * ops(k.gradient)
    )  # fmt: skip
    total = k.horizon * per_step + ops(k.prologue) + ops(k.post) + ops(k.constants)
    constrained = _constrained_steps(k)
    if k.soft_rows is not None:
        total += constrained * ops(k.soft_rows)
    for once in (k.thrust_rows, k.thrust_bounds):
        total += 0 if once is None else ops(once)
    total += (constrained * k.rows_per_step + k.n_thrust) * ops(k.ldp_row)
    return total + k.n_z**3


def code_operations(kernels: CompactKernels) -> int:
    """CasADi operations of the step's generated code: every kernel once (straight-line
    code; the loops call them)."""
    return sum(operation_count(f, per_call=False) for f in kernels.functions)


def _spread(value: float, factor: float, bounds: tuple[float, float]) -> str:
    lo, hi = (value / factor * b for b in bounds)
    return f"{lo / 1e6:.2f}-{hi / 1e6:.2f} M"


def estimated_instructions(kernels: CompactKernels) -> Figure:
    """Host instructions per warm step, estimated (`INSTRUCTIONS_PER_OP`)."""
    value = step_operations(kernels) * INSTRUCTIONS_PER_OP
    spread = _spread(value, INSTRUCTIONS_PER_OP, INSTRUCTIONS_PER_OP_RANGE)
    return Figure(value, f"estimated, {spread}")


def estimated_text(kernels: CompactKernels) -> Figure:
    """Cortex-M7 text of the step [B], estimated (`TEXT_BYTES_PER_OP`)."""
    ops = code_operations(kernels)
    lo, hi = (ops * b / 1024 for b in TEXT_BYTES_PER_OP_RANGE)
    return Figure(ops * TEXT_BYTES_PER_OP, f"estimated, {lo:.0f}-{hi:.0f} KB")


def callgrind_instructions(program: Path, records: Path, count: int) -> float | None:
    """Host instructions per step of the built example `program` over `count` records
    (callgrind: one pass solving each record minus one only reading them), None where
    valgrind is not installed or the run failed."""
    if shutil.which("valgrind") is None or count < 1:
        return None
    totals = []
    with tempfile.TemporaryDirectory() as scratch:
        for reps in (0, 1):
            out = Path(scratch) / f"callgrind-{reps}.out"
            done = subprocess.run(
                ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                 str(program), str(records), str(reps)],
                capture_output=True, cwd=program.parent, check=False,
            )  # fmt: skip
            match = _SUMMARY.search(out.read_text()) if out.is_file() else None
            if done.returncode != 0 or match is None:
                return None
            totals.append(int(match.group(1)))
    return (totals[1] - totals[0]) / count


def runtime_state_bytes(
    out: Path, board: Board = Board.MPS2_AN500, precision: Precision = Precision.DOUBLE
) -> int | None:
    """sizeof(uuv_controller_state) on `board`'s CPU [B] (default the Cortex-M7) for the
    export in `out` in its `precision` (its ``controller/`` header, the phases' headers):
    the bss of one such variable compiled with arm-none-eabi-gcc. None where the toolchain
    or the runtime is missing."""
    controller = out / "controller"
    if missing_tools() or not (controller / "uuv_controller.h").is_file():
        return None
    includes = [controller, out / "daqp" / "include"]
    includes += [p.parent for p in sorted(out.glob("*/uuv_*_step.h"))]
    with tempfile.TemporaryDirectory() as scratch:
        source = Path(scratch) / "uuv_budget_state.c"
        source.write_text('#include "uuv_controller.h"\nuuv_controller_state uuv_budget_state;\n')
        try:
            sizes = cortex_m7_size([source], includes, Path(scratch), board, precision)
            return int(sizes["bss"])
        except CodegenError:
            return None


def phase_cost(
    solver: PhaseSolver,
    instructions: float | None = None,
    text_bytes: float | None = None,
    state_bytes: float | None = None,
    precision: Precision = Precision.DOUBLE,
    board: Board = Board.MPS2_AN500,
) -> PhaseCost:
    """A phase's step: its work arrays computed (`step_work_sizes`, 32-bit sizes, reals of
    `precision`), its instructions and text as measured where given (the text and runtime
    state on `board`'s CPU), else estimated from its kernels (a qrqp phase has none: not
    known)."""
    kernels = solver.problem.kernels
    if instructions is not None:
        counted: Figure | None = Figure(instructions, "measured, callgrind")
    else:
        counted = None if kernels is None else estimated_instructions(kernels)
    if text_bytes is not None:
        text: Figure | None = Figure(text_bytes, f"{board.spec.cpu} -O2, arm-none-eabi-size")
    else:
        text = None if kernels is None else estimated_text(kernels)
    work = step_work_sizes(solver).bytes(**{**WORK_BYTES_32BIT, "real": precision.real_bytes})
    ram = Figure(work, "32-bit sizes")
    state = None if state_bytes is None else Figure(state_bytes, board.spec.cpu)
    return PhaseCost(solver.phase.value, solver.spec.dt, counted, text, ram, state)


def _kb(value: float) -> str:
    return f"{value / 1024:.1f} KB"  # KB = 1024 B, as the budget's 64 KB


def budget_lines(cost: PhaseCost, target: TargetBudget) -> tuple[str, list[str]]:
    """A phase's line against `target` and a `warning:`-ready line for each figure over
    its budget (instructions: their time at `clock_hz` against `cpu_share` of the period)."""
    parts, over = [], []
    allowed = target.allowed_seconds(cost.period_s)
    where = f"on {target.name}@{target.clock_hz / 1e6:g}MHz"
    if cost.instructions is not None:
        n = cost.instructions.value
        t = target.step_seconds(n)
        share = t / cost.period_s
        parts.append(
            f"{n / 1e6:.2f} M instructions ({cost.instructions.how}) = {t * 1e3:.2f} ms {where}, "
            f"{100 * share:.1f} % of {cost.period_s * 1e3:g} ms "
            f"(budget {100 * target.cpu_share:g} %)"
        )
        if t > allowed:
            over.append(
                f"{cost.phase} phase step {n / 1e6:.2f} M instructions = {t * 1e3:.2f} ms {where} "
                f"is {100 * share:.1f} % of its {cost.period_s * 1e3:g} ms period, over the "
                f"budget of {100 * target.cpu_share:g} % ({allowed * 1e3:.2f} ms)"
            )
    else:
        parts.append("instructions not known (no compact step)")
    if cost.text is not None:
        parts.append(f"text {_kb(cost.text.value)} ({cost.text.how}) of {_kb(target.text_bytes)}")
        if cost.text.value > target.text_bytes:
            over.append(
                f"{cost.phase} phase step text {_kb(cost.text.value)} ({cost.text.how}) is over "
                f"{target.name}'s budget of {_kb(target.text_bytes)}"
            )
    if cost.state is None:
        ram, what = cost.ram.value, f"work arrays {_kb(cost.ram.value)}"
    else:
        ram = cost.state.value
        what = f"work arrays {_kb(cost.ram.value)}, runtime state with them {_kb(ram)}"
    parts.append(f"{what} of {_kb(target.ram_bytes)}")
    if ram > target.ram_bytes:
        over.append(
            f"{cost.phase} phase {what}: over {target.name}'s RAM budget of {_kb(target.ram_bytes)}"
        )
    return f"budget {cost.phase}: " + "; ".join(parts), over
