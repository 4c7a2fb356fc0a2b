"""The processor-in-the-loop image: the C controller runtime on an emulated Cortex-M board.

``OUT/firmware/pil.elf`` (``make -C OUT/firmware pil``; `codegen/templates/firmware/
pil_main.c`) is the runtime of ``OUT/controller`` with both phases and DAQP, serving the
SIL protocol (`controller.sil`) on the board's UART0 instead of a pipe, all memory static,
on the scenario's ``target.board`` (`Board`: QEMU's mps2-an500, a Cortex-M7, by default;
mps2-an386, a Cortex-M4F) in its ``target.precision`` (`Precision`).
`pil_image` builds it once per content key into the build cache, as `sil_program` builds
`uuv_sil`; `qemu_command` is the line that runs it with the UART on stdin/stdout and
QEMU's instruction counting on (``-icount shift=0``: the board's clock advances 1 ns per
executed instruction, so the step time the board measures is its instruction count).
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

from uuv_casadi.codegen import entries
from uuv_casadi.codegen.cache import content_key
from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.codegen.controller_export import sil_key, write_controller
from uuv_casadi.codegen.entries import CacheRoot
from uuv_casadi.codegen.export import export_solvers
from uuv_casadi.codegen.firmware import (
    CROSS_PACKAGES,
    Board,
    Precision,
    build_firmware,
    firmware_size,
    missing_tools,
    write_firmware_sources,
)
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import PhaseSolver
from uuv_casadi.model.params import VehicleParams

PIL_SYMBOL = "pil"  # the image's cache folder: pil-<key>
IMAGE_PATH = "firmware/pil.elf"
SIZES_PATH = "firmware/pil_size.json"
#: QEMU's virtual nanoseconds per instruction under ``-icount shift=0``.
NS_PER_INSTRUCTION = 1.0


@dataclass(frozen=True)
class PilImage:
    """A built image, its sizes (text, data, bss in bytes: ``arm-none-eabi-size``), the
    board it runs on and its precision."""

    elf: Path
    sizes: dict[str, int]
    board: Board = Board.MPS2_AN500
    precision: Precision = Precision.DOUBLE


def qemu_command(elf: Path, board: Board = Board.MPS2_AN500) -> tuple[str, ...]:
    """QEMU's `board` running `elf`, UART0 on stdin/stdout, semihosting for its exit
    and error lines, instructions counted (``-icount shift=0``)."""
    return (
        "qemu-system-arm", "-M", board.spec.machine, "-display", "none", "-monitor", "none",
        "-serial", "stdio", "-semihosting", "-icount", "shift=0", "-kernel", str(elf),
    )  # fmt: skip


def _cross_compiler_version() -> str:
    proc = subprocess.run(
        ["arm-none-eabi-gcc", "--version"], capture_output=True, text=True, check=False
    )
    return proc.stdout.splitlines()[0] if proc.stdout else ""


def pil_image(
    solvers: dict[Phase, PhaseSolver],
    vehicle: VehicleParams,
    with_lag: bool,
    config: str,
    board: Board = Board.MPS2_AN500,
    precision: Precision = Precision.DOUBLE,
) -> PilImage:
    """The scenario's processor-in-the-loop image for `board` in `precision`, built once
    per content key (the SIL program's key, which covers every template, the cross
    compiler's version, the board and the precision) into the build cache; a missing
    cross compiler or QEMU is one line naming the packages."""
    missing = missing_tools()
    if missing:
        raise CodegenError(
            f"--controller pil needs {', '.join(missing)} on PATH (Debian: apt-get install "
            f"{' '.join(CROSS_PACKAGES)})"
        )
    cache = CacheRoot.open()
    key = content_key(
        PIL_SYMBOL, sil_key(solvers, vehicle, with_lag), _cross_compiler_version(),
        *(() if (board, precision) == (Board.MPS2_AN500, Precision.DOUBLE)
          else (board.value, precision.value)),
    )  # fmt: skip
    folder = cache.entry(entries.entry_name(PIL_SYMBOL, key))
    if _verified(folder, key):
        return _image(folder, board, precision)
    staging = cache.staging(PIL_SYMBOL)
    try:
        keys = {phase: "pil" for phase in solvers}
        export_solvers(solvers, staging, config, keys, precision=precision)
        write_controller(staging, solvers, vehicle, with_lag)
        phases = [phase.value for phase in solvers]
        firmware = write_firmware_sources(staging, phases, board, precision)
        elf = build_firmware(firmware, image="pil.elf")
        (staging / SIZES_PATH).write_text(json.dumps(firmware_size(elf)))
        entries.write_manifest(staging, PIL_SYMBOL, key, entries.tree_sha256(staging))
        cache.publish(staging, folder, lambda: _verified(folder, key))
    finally:
        cache.remove(staging)
    return _image(folder, board, precision)


def _verified(folder: Path, key: str) -> bool:
    files = entries.verified_files(folder, PIL_SYMBOL, key)
    return files is not None and {IMAGE_PATH, SIZES_PATH} <= set(files)


def _image(folder: Path, board: Board, precision: Precision) -> PilImage:
    sizes = json.loads((folder / SIZES_PATH).read_text())
    return PilImage(folder / IMAGE_PATH, sizes, board, precision)
