"""A bare-metal Cortex-M test firmware for the exported phases, run under QEMU.

``write_firmware(OUT, phases)`` writes ``OUT/firmware/``: a vector table and reset handler
(``startup.c``), a linker script for the target's QEMU board (`Board`: ``mps2-an500``, a
Cortex-M7 with a double-precision FPU, by default; ``mps2-an386``, a Cortex-M4F with a
single-precision one, for a single-precision build: `Precision`), a ``main.c`` that runs
every phase's step on a few recorded inputs compiled into the image (``records.h``,
generated here) and prints every output over semihosting as the hex of its bits, and a
Makefile (``make``, ``make run``). It proves that the generated C runs on a
microcontroller-class CPU with hard-float arithmetic of the build's precision, newlib's
libm and no heap, and gives the same numbers as the host build of the same precision.

The firmware compiles the phases' sources where ``uuv-casadi codegen`` wrote them
(``OUT/<phase>/*.c`` except ``main.c``, and ``OUT/daqp/src/*.c`` if a QP solver is
shipped as sources), so it is always built from the export next to it.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.codegen.generate import WorkSizes, render, templates_dir
from uuv_casadi.formulation.signature import StepInputs
from uuv_casadi.formulation.solvers import PhaseSolver

#: Records per phase compiled into the firmware image.
FIRMWARE_RECORDS = 4

#: Copied verbatim from codegen/templates/firmware.
STATIC_FILES = ("firmware.h", "startup.c", "main.c", "pil_main.c", "mps2_an500.ld", "mps2_an386.ld")


class Precision(Enum):
    """The C type of ``casadi_real`` in an export, its runtime and DAQP (a scenario's
    ``target.precision``): ``double`` (the default) or ``single`` (``float`` throughout the
    step, DAQP built with ``DAQP_SINGLE_PRECISION``; for parts with a single-precision
    FPU only, such as the Cortex-M4F)."""

    DOUBLE = "double"
    SINGLE = "single"

    @property
    def c_type(self) -> str:
        """``double`` or ``float``."""
        return "double" if self is Precision.DOUBLE else "float"

    @property
    def real_bytes(self) -> int:
        """Bytes of one casadi_real [B]."""
        return 8 if self is Precision.DOUBLE else 4

    @property
    def dtype(self) -> str:
        """The numpy type of a casadi_real (``<f8`` or ``<f4``)."""
        return "<f8" if self is Precision.DOUBLE else "<f4"

    @property
    def defines(self) -> str:
        """The preprocessor flags every C file of such a build is compiled with (the
        runtime's and DAQP's casadi_real / c_float; the step's comes from its header)."""
        if self is Precision.DOUBLE:
            return ""
        return "-DUUV_SINGLE_PRECISION -Dcasadi_real=float -DDAQP_SINGLE_PRECISION"


@dataclass(frozen=True)
class BoardSpec:
    """A QEMU board the firmware runs on: its machine name (``qemu-system-arm -M``), CPU,
    GCC's flags for it, its linker script (codegen/templates/firmware) and whether its FPU
    does double precision in hardware."""

    machine: str
    cpu: str
    arch: str
    linker_script: str
    double_fpu: bool


class Board(Enum):
    """A scenario's ``target.board``: the QEMU board of the firmware and of PIL."""

    MPS2_AN500 = "mps2-an500"
    MPS2_AN386 = "mps2-an386"

    @property
    def spec(self) -> BoardSpec:
        return BOARDS[self]


BOARDS = {
    Board.MPS2_AN500: BoardSpec(
        "mps2-an500", "Cortex-M7",
        "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb", "mps2_an500.ld", True,
    ),
    Board.MPS2_AN386: BoardSpec(
        "mps2-an386", "Cortex-M4F",
        "-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb", "mps2_an386.ld", False,
    ),
}  # fmt: skip

#: The tools `make` and `make run` call.
CROSS_TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm")
#: The Debian packages that provide them (and newlib, the C library the images link).
CROSS_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")

_OUT_LINE = re.compile(r"^out (\S+) (\d+) (-?\d+):((?: [0-9a-f]{16})*)$")
_DONE_LINE = re.compile(r"^done: (\d+)$")
_SIZE_LINE = re.compile(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+\s+[0-9a-fA-F]+\s")


@dataclass(frozen=True)
class FirmwarePhase:
    """One exported phase as the firmware sees it: its folder name (``OUT/<name>``), step
    symbol, work-array entries (`WorkSizes`), output values per call and
    the input records (each flat: signature order, column-major, like example_input.txt)."""

    name: str
    symbol: str
    sizes: WorkSizes
    n_out_values: int
    records: tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class FirmwareRun:
    """What one QEMU run printed: per phase, per record, the step's status and outputs."""

    outputs: dict[str, list[np.ndarray]]
    statuses: dict[str, list[int]]
    seconds: float


def flat_record(record: StepInputs) -> tuple[float, ...]:
    """A record's input values in signature order, each input column-major."""
    return tuple(
        float(x) for value in record.values() for x in np.asarray(value, dtype=float).ravel("F")
    )


def spread(records: Sequence[StepInputs], count: int = FIRMWARE_RECORDS) -> list[StepInputs]:
    """`count` records evenly spaced over `records`, first and last included."""
    if count >= len(records):
        return list(records)
    if count == 1:
        return [records[0]]
    return [records[round(k * (len(records) - 1) / (count - 1))] for k in range(count)]


def firmware_phase(
    solver: PhaseSolver, sizes: WorkSizes, records: Sequence[StepInputs]
) -> FirmwarePhase:
    """The firmware's view of one exported phase (`sizes`: ExportedPhase.sizes)."""
    fn = solver.function
    n_out = sum(fn.sparsity_out(i).nnz() for i in range(fn.n_out()))
    return FirmwarePhase(
        solver.phase.value, solver.symbol, sizes, n_out, tuple(map(flat_record, records))
    )


def _c_double(x: float) -> str:
    """An exact C99 literal: hex float, or the math.h macro of a non-finite value."""
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return x.hex()


def _phase_block(p: FirmwarePhase) -> str:
    s = p.symbol
    n_in = len(p.records[0])
    values = ",\n".join(
        "    " + ", ".join(_c_double(x) for x in record[k : k + 4])
        for record in p.records
        for k in range(0, n_in, 4)
    )
    sz = p.sizes.allocated()
    return (
        f"/* {p.name}: {len(p.records)} records of {n_in} input values; work arrays from the\n"
        f" * export's sizes, in .work (external RAM, see mps2_an500.ld). */\n"
        f"static const casadi_real {s}_records[{len(p.records) * n_in}] = {{\n{values}\n}};\n"
        f"static const casadi_real *{s}_arg[{sz.arg}];\n"
        f"static casadi_real *{s}_res[{sz.res}];\n"
        f'static casadi_int {s}_iw[{sz.iw}] __attribute__((section(".work")));\n'
        f'static casadi_real {s}_w[{sz.w}] __attribute__((section(".work")));\n'
        f"static casadi_real {s}_outputs[{max(1, p.n_out_values)}];\n"
    )


def _phase_entry(p: FirmwarePhase) -> str:
    s = p.symbol
    sz = p.sizes.allocated()
    return (
        f'    {{"{p.name}", {s}, {s}_n_in, {s}_n_out, {s}_sparsity_in, {s}_sparsity_out,\n'
        f"     {s}_work, {s}_checkout, {s}_release, {s}_incref, {s}_decref,\n"
        f"     {s}_records, {len(p.records)}, {len(p.records[0])}, {p.n_out_values},\n"
        f"     {s}_arg, {s}_res, {s}_iw, {s}_w, {s}_outputs,\n"
        f"     {sz.arg}, {sz.res}, {sz.iw}, {sz.w}}},\n"
    )


def render_records_h(phases: Sequence[FirmwarePhase]) -> str:
    """records.h: the phases' headers, recorded inputs, static work arrays, phase table."""
    includes = "".join(f'#include "{p.symbol}.h"\n' for p in phases)
    blocks = "\n".join(_phase_block(p) for p in phases)
    entries = "".join(_phase_entry(p) for p in phases)
    return (
        "/* Generated by `uuv-casadi codegen`: the firmware's phases and their recorded\n"
        " * inputs (exact hex-float literals). Included once, by main.c. */\n"
        "#ifndef UUV_FIRMWARE_RECORDS_H\n#define UUV_FIRMWARE_RECORDS_H\n\n"
        f"#include <math.h>\n\n{includes}\n"
        '#include "firmware.h"\n\n'
        f"{blocks}\n"
        f"static const struct fw_phase fw_phases[{len(phases)}] = {{\n{entries}}};\n\n"
        "#endif\n"
    )


def write_firmware(
    out: Path,
    phases: Sequence[FirmwarePhase],
    board: Board = Board.MPS2_AN500,
    precision: Precision = Precision.DOUBLE,
) -> Path:
    """Write ``out/firmware/`` for the phases exported to ``out/<phase.name>/``; returns it.

    Besides the sources it writes ``records_<phase>.txt``, the same records in the
    example-input format, so a host build can be run on exactly what the firmware runs:
    ``out/<phase>/<symbol>_example -p out/firmware/records_<phase>.txt``.
    """
    if not phases or any(not p.records for p in phases):
        raise CodegenError("the firmware needs at least one phase with at least one record")
    for p in phases:
        if any(len(r) != len(p.records[0]) for r in p.records):
            raise CodegenError(f"firmware phase {p.name}: records of different lengths")
    folder = write_firmware_sources(out, [p.name for p in phases], board, precision)
    (folder / "records.h").write_text(render_records_h(phases))
    for p in phases:
        lines = (" ".join(f"{x:.17g}" for x in record) for record in p.records)
        (folder / f"records_{p.name}.txt").write_text("\n".join(lines) + "\n")
    return folder


def write_firmware_sources(
    out: Path,
    phase_names: Sequence[str],
    board: Board = Board.MPS2_AN500,
    precision: Precision = Precision.DOUBLE,
) -> Path:
    """``out/firmware/``'s fixed sources and Makefile for the phases in ``out/<name>/``
    (all the processor-in-the-loop image needs; the test image also needs records.h), for
    `board` and the export's `precision`."""
    folder = out / "firmware"
    folder.mkdir(parents=True, exist_ok=True)
    source = templates_dir() / "firmware"
    for name in STATIC_FILES:
        shutil.copyfile(source / name, folder / name)
    spec = board.spec
    makefile = render(
        "firmware/Makefile.in",
        {
            "phases": " ".join(phase_names),
            "cpu": spec.cpu,
            "machine": spec.machine,
            "arch": spec.arch,
            "linker_script": spec.linker_script,
            "defines": precision.defines,
        },
    )
    (folder / "Makefile").write_text(makefile)
    return folder


def missing_tools() -> list[str]:
    """The cross tools (compiler, size, QEMU) that are not on PATH."""
    return [tool for tool in CROSS_TOOLS if shutil.which(tool) is None]


def build_firmware(folder: Path, jobs: int = 2, image: str = "firmware.elf") -> Path:
    """`make IMAGE` in the firmware folder (output in folder/make.log); returns the image
    (firmware.elf, the test image, or pil.elf, the processor-in-the-loop one)."""
    missing = missing_tools() + ([] if shutil.which("make") else ["make"])
    if missing:
        raise CodegenError(
            f"building the firmware needs {', '.join(missing)} on PATH (Debian: apt-get "
            f"install {' '.join(CROSS_PACKAGES)})"
        )
    log = folder / "make.log"
    with log.open("w") as handle:
        proc = subprocess.run(
            ["make", "-C", str(folder), f"-j{jobs}", image],
            stdout=handle,
            stderr=subprocess.STDOUT,
            check=False,
        )
    elf = folder / image
    if proc.returncode != 0 or not elf.is_file():
        raise CodegenError(f"building the firmware failed (exit {proc.returncode}); see {log}")
    return elf


def firmware_size(elf: Path) -> dict[str, int]:
    """text, data and bss bytes of an image (``arm-none-eabi-size``, Berkeley format:
    text = code and constants, data = initialised RAM, bss = zeroed RAM incl. the stack
    and the work arrays)."""
    proc = subprocess.run(
        ["arm-none-eabi-size", str(elf)], capture_output=True, text=True, check=False
    )
    rows = [m for line in proc.stdout.splitlines() if (m := _SIZE_LINE.match(line))]
    if proc.returncode != 0 or len(rows) != 1:
        raise CodegenError(f"arm-none-eabi-size {elf} failed: {proc.stderr.strip()[:200]}")
    text, data, bss = map(int, rows[0].groups())
    return {"text": text, "data": data, "bss": bss}


#: The firmware Makefile's flags besides the board's (`BoardSpec.arch`).
FIRMWARE_FLAGS = ("-std=c99", "-O2", "-ffunction-sections", "-fdata-sections",
                  "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter")  # fmt: skip
#: The Cortex-M7 target of the firmware Makefile.
CORTEX_M7_FLAGS = (*BOARDS[Board.MPS2_AN500].arch.split(), *FIRMWARE_FLAGS)


def cortex_m7_size(
    sources: Sequence[Path],
    include_dirs: Sequence[Path],
    build: Path,
    board: Board = Board.MPS2_AN500,
    precision: Precision = Precision.DOUBLE,
) -> dict:
    """text, data and bss bytes of `sources` compiled for `board`'s CPU (default the
    Cortex-M7) in `precision` (the objects' sum, before the linker drops unused sections:
    an upper bound on what an image holds)."""
    compiler = shutil.which("arm-none-eabi-gcc")
    if compiler is None or shutil.which("arm-none-eabi-size") is None:
        raise CodegenError("arm-none-eabi-gcc/arm-none-eabi-size are not on PATH")
    build.mkdir(parents=True, exist_ok=True)
    objects = []
    for source in sources:
        obj = build / f"{source.stem}.o"
        flags = (*board.spec.arch.split(), *FIRMWARE_FLAGS, *precision.defines.split())
        cmd = [compiler, *flags, *(f"-I{d}" for d in include_dirs),
               "-c", str(source), "-o", str(obj)]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise CodegenError(f"arm-none-eabi-gcc {source.name}: {proc.stderr.strip()[:200]}")
        objects.append(str(obj))
    proc = subprocess.run(
        ["arm-none-eabi-size", "-t", *objects], capture_output=True, text=True, check=False
    )
    total = [line for line in proc.stdout.splitlines() if "(TOTALS)" in line]
    if proc.returncode != 0 or not total:
        raise CodegenError(f"arm-none-eabi-size failed: {proc.stderr.strip()[:200]}")
    text, data, bss = map(int, total[0].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def parse_firmware_output(text: str) -> tuple[dict[str, list[np.ndarray]], dict[str, list[int]]]:
    """Outputs and statuses from the firmware's ``out <phase> <record> <status>: <bits>...``
    lines; the records of each phase must come in order and a ``done: 0`` line must end
    the output."""
    outputs: dict[str, list[np.ndarray]] = {}
    statuses: dict[str, list[int]] = {}
    done = None
    for line in text.splitlines():
        if match := _OUT_LINE.match(line.strip()):
            phase, record, status, bits = match.groups()
            if int(record) != len(outputs.setdefault(phase, [])):
                raise CodegenError(f"firmware output: record {record} of {phase} out of order")
            outputs[phase].append(np.frombuffer(bytes.fromhex(bits.replace(" ", "")), ">f8"))
            statuses.setdefault(phase, []).append(int(status))
        elif match := _DONE_LINE.match(line.strip()):
            done = int(match.group(1))
    if done != 0:
        raise CodegenError(f"the firmware did not finish cleanly: {text.strip()[-300:]!r}")
    return outputs, statuses


def run_firmware(
    folder: Path, timeout_s: float = 120.0, board: Board = Board.MPS2_AN500
) -> FirmwareRun:
    """Run firmware.elf under ``qemu-system-arm -M <board> -semihosting`` and parse it."""
    if shutil.which("qemu-system-arm") is None:
        raise CodegenError("running the firmware needs qemu-system-arm on PATH")
    cmd = ["qemu-system-arm", "-M", board.spec.machine, "-semihosting", "-nographic",
           "-monitor", "none", "-kernel", str(folder / "firmware.elf")]  # fmt: skip
    start = time.perf_counter()
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=timeout_s
        )
    except subprocess.TimeoutExpired as exc:
        raise CodegenError(f"the firmware did not finish within {timeout_s:.0f} s") from exc
    seconds = time.perf_counter() - start
    text = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise CodegenError(f"the firmware failed (exit {proc.returncode}): {text.strip()[-300:]}")
    outputs, statuses = parse_firmware_output(text)
    return FirmwareRun(outputs, statuses, seconds)
