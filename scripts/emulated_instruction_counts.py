"""Instructions per MPC step on the emulated targets: aarch64 Linux under qemu-aarch64 and the
Cortex-M7 firmware under qemu-system-arm (a count, not a time: QEMU's clock is not the
CPU's).

The paper scenario is exported (`uuv-casadi codegen`), each phase's example program built
for aarch64 (static, as the export README says) and run on the first recorded steps of the
benchmark's recording, and the firmware built and run on its compiled-in records. QEMU logs
every translated block's instructions (``-d in_asm``) and every block it executes
(``-d exec,nochain``); a block counts if it starts inside a function of the step (its own
sources, CasADi's kernels, DAQP, found by name in the objects with ``nm``), so parsing,
printing and start-up do not. The count over the records, divided by them, is the
instructions of one step, warm-started as in the mission (the firmware's records are a few
spread over the recording, so its warm starts start from a less related working set).

    python scripts/emulated_instruction_counts.py [configs/paper_docking.yaml] [--steps N]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

from uuv_casadi.bench import recorded_inputs
from uuv_casadi.codegen.export import write_example_input
from uuv_casadi.codegen.firmware import FIRMWARE_RECORDS
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.scenario import load_scenario

TOOLS = ("aarch64-linux-gnu-gcc", "aarch64-linux-gnu-nm", "qemu-aarch64", "arm-none-eabi-gcc",
         "arm-none-eabi-nm", "qemu-system-arm", "make")  # fmt: skip
_BLOCK = re.compile(r"^IN:[^\n]*\n((?:0x[0-9a-f]+:[^\n]*\n)+)", re.MULTILINE)
_EXEC = re.compile(r"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/", re.MULTILINE)


def defined_functions(nm: str, objects: list[Path]) -> set[str]:
    """Names of the functions (text symbols) the objects define."""
    out = subprocess.run([nm, "--defined-only", *map(str, objects)], capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    return {line.split()[2] for line in out.splitlines() if len(line.split()) == 3
            and line.split()[1] in "tT"}  # fmt: skip


def ranges(nm: str, image: Path, names: set[str]) -> list[tuple[int, int]]:
    """[start, end) of each function `names` holds in the linked image."""
    out = subprocess.run([nm, "-S", "--defined-only", str(image)], capture_output=True,
                         text=True, check=True).stdout  # fmt: skip
    found = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tT" and parts[3] in names:
            start = int(parts[0], 16) & ~1  # Thumb: the low bit marks the mode
            found.append((start, start + int(parts[1], 16)))
    return sorted(found)


def step_instructions(log: Path, own: dict[str, list], shared: list) -> Counter:
    """Instructions QEMU executed (its in_asm and exec log) in blocks starting inside each
    label's `own` spans, plus those in the `shared` spans (DAQP) while that label's code
    ran last."""
    text = log.read_text(errors="replace")
    size = {}
    for body in _BLOCK.findall(text):
        lines = body.splitlines()
        size[int(lines[0].split(":")[0], 16)] = len(lines)

    def within(pc: int, spans: list) -> bool:
        return any(lo <= pc < hi for lo, hi in spans)

    totals: Counter = Counter()
    label = None
    for match in _EXEC.finditer(text):
        pc = int(match.group(1), 16)
        for name, spans in own.items():
            if within(pc, spans):
                label = name
                break
        else:
            if label is None or not within(pc, shared):
                continue
        totals[label] += size.get(pc, 0)
    return totals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="configs/paper_docking.yaml")
    parser.add_argument("--steps", type=int, default=8, help="recorded steps per phase (aarch64)")
    args = parser.parse_args()
    missing = [tool for tool in TOOLS if shutil.which(tool) is None]
    if missing:
        raise SystemExit(f"missing {', '.join(missing)} (see .ci/run for the Debian packages)")
    scenario = load_scenario(args.config)
    solvers = build_phase_solvers(scenario.vehicle, scenario.mpc)
    recorded = recorded_inputs(scenario, solvers)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "export"
        subprocess.run([sys.executable, "-m", "uuv_casadi.cli", "codegen", args.config,
                        "--out", str(out)], check=True, capture_output=True)  # fmt: skip
        daqp = sorted((out / "daqp" / "src").glob("*.c"))
        for phase, solver in solvers.items():
            folder = out / phase.value
            steps = recorded[phase][: args.steps]
            records = write_example_input(folder, steps, "records.txt")
            subprocess.run(["make", "-C", str(folder), "clean"], check=True, capture_output=True)
            subprocess.run(["make", "-C", str(folder), "example", "CC=aarch64-linux-gnu-gcc",
                            "LDFLAGS=-static"], check=True, capture_output=True)  # fmt: skip
            exe = folder / f"{solver.symbol}_example"
            nm = "aarch64-linux-gnu-nm"
            own = defined_functions(nm, list(folder.glob("uuv_*.o")))
            shared = defined_functions(nm, list(folder.glob("daqp_*.o")))
            log = Path(tmp) / f"{phase.value}.log"
            subprocess.run(["qemu-aarch64", "-d", "in_asm,exec,nochain", "-D", str(log),
                            str(exe), str(records)], check=True, capture_output=True)  # fmt: skip
            spans = {phase.value: ranges(nm, exe, own)}
            count = step_instructions(log, spans, ranges(nm, exe, shared))[phase.value]
            print(f"aarch64    {phase.value:5} {count / len(steps) / 1e6:.3f} M instructions per "
                  f"step ({len(steps)} recorded steps, warm-started)")  # fmt: skip
            log.unlink()
        firmware = out / "firmware"
        subprocess.run(["make", "-C", str(firmware), "firmware.elf"], check=True,
                       capture_output=True, env={**os.environ, "MAKEFLAGS": "-j2"})  # fmt: skip
        elf = firmware / "firmware.elf"
        log = Path(tmp) / "firmware.log"
        subprocess.run(["qemu-system-arm", "-M", "mps2-an500", "-semihosting", "-nographic",
                        "-monitor", "none", "-d", "in_asm,exec,nochain", "-D", str(log),
                        "-kernel", str(elf)], check=True, capture_output=True,
                       stdin=subprocess.DEVNULL, timeout=600)  # fmt: skip
        nm = "arm-none-eabi-nm"
        objects = list(firmware.rglob("*.o"))
        daqp_stems = {p.stem for p in daqp}
        shared = defined_functions(nm, [p for p in objects if p.stem.split("_")[-1] in daqp_stems])
        own = {
            phase.value: ranges(nm, elf, {n for n in defined_functions(nm, objects)
                                          if n.startswith(solver.symbol)})
            for phase, solver in solvers.items()
        }  # fmt: skip
        totals = step_instructions(log, own, ranges(nm, elf, shared))
        for phase in solvers:
            print(f"cortex-m7  {phase.value:5} {totals[phase.value] / FIRMWARE_RECORDS / 1e6:.3f} "
                  f"M instructions per step ({FIRMWARE_RECORDS} records spread over the "
                  "recording, warm-started one from another)")  # fmt: skip


if __name__ == "__main__":
    main()
