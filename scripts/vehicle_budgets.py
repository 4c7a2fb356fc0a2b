"""Every shipped vehicle's exported step against the embedded budget: a markdown table.

For each docking scenario (default: one per shipped vehicle) and phase, the step is
exported, built and run under valgrind's callgrind on the benchmark's recorded
closed-loop inputs, as `scripts/instruction_counts.py` does (its `instructions` and
`where_it_goes`): host instructions per warm step (one pass solving each record, each QP
warm-started from the last, minus one only reading them), split into the discretisation,
the condensing and the QP; the step's Cortex-M7 text (-O2, arm-none-eabi-size of the
step's objects, DAQP apart: `codegen.package.step_memory`); its work arrays on a 32-bit
CPU. Each figure is held against the budget issue 34 sets every vehicle: the paper
vehicle's 1.0 M host instructions per warm step, and the scenario's `target:` RAM and text
(default 64 KB each, the Cortex-M7's `codegen.budget.TargetBudget`).

    python scripts/vehicle_budgets.py [CONFIG ...] [--steps N] [--keep DIR]

It prints the commit measured (and whether the tree differed from it) and the machine.
To measure a commit while a shared tree changes, run it in a clone of that commit (with
the clone first on PYTHONPATH, and its codegen/templates, configs and models linked into
uuv_casadi/ where an editable install of another checkout would find them).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from instruction_counts import instructions, where_it_goes

from uuv_casadi.bench import recorded_inputs
from uuv_casadi.codegen.budget import WORK_BYTES_32BIT
from uuv_casadi.codegen.compiled import solver_key
from uuv_casadi.codegen.example import make
from uuv_casadi.codegen.export import export_solvers, write_example_input
from uuv_casadi.codegen.firmware import missing_tools
from uuv_casadi.codegen.generate import templates_dir
from uuv_casadi.codegen.package import step_memory
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
#: One docking scenario per shipped vehicle (models/*.yaml but the mother ships and the
#: cross-model set): the paper's, the six-thruster BlueROV2, the BlueROV2 Heavy, the
#: RexROV2, the RexROV and the Girona 500.
CONFIGS = (
    "configs/paper_docking.yaml",
    "configs/bluerov2_six_thrusters.yaml",
    "configs/bluerov2_docking.yaml",
    "configs/scenarios/rexrov2_docking.yaml",
    "configs/rexrov_docking.yaml",
    "configs/girona500_docking.yaml",
)
#: Issue 34's budget: the paper vehicle's host instructions per warm step, every vehicle.
INSTRUCTION_BUDGET = 1.0e6
#: The parts of `where_it_goes` the table names (the rest: post and glue).
PARTS = ("discretisation", "condensing", "QP")


@dataclass(frozen=True)
class PhaseBudget:
    """One phase's measured step: instructions per warm step (host, callgrind) and their
    shares by part, Cortex-M7 step text [B] (None: no arm-none-eabi-gcc), work arrays on a
    32-bit CPU [B], and the budget it is held against (text and RAM [B])."""

    config: str
    vehicle: str
    phase: str
    instructions: float
    shares: dict[str, float]
    text_bytes: int | None
    work_bytes: int
    text_budget: int
    ram_budget: int

    def over(self) -> list[str]:
        """What exceeds its budget ("instructions", "text", "work arrays")."""
        out = ["instructions"] if self.instructions > INSTRUCTION_BUDGET else []
        if self.text_bytes is not None and self.text_bytes > self.text_budget:
            out.append("text")
        return out + (["work arrays"] if self.work_bytes > self.ram_budget else [])


def part_share(shares: dict[str, float], part: str) -> float:
    """The share of the step in the `where_it_goes` group whose label starts with `part`."""
    return sum(v for k, v in shares.items() if k.startswith(part))


def measure(config: str, steps: int, scratch: Path) -> list[PhaseBudget]:
    """Each phase of `config`'s MPC exported into `scratch`, built and measured."""
    scenario = load_scenario(config)
    solvers = build_phase_solvers(scenario.vehicle, scenario.mpc)
    recorded = recorded_inputs(scenario, solvers)
    keys = {phase: solver_key(solver) for phase, solver in solvers.items()}
    folders = export_solvers(solvers, scratch, config, keys)
    target = scenario.settings.target
    rows = []
    for phase, solver in solvers.items():
        exported = folders[phase]
        records = write_example_input(exported.folder, recorded[phase][:steps], "records.txt")
        count = len(recorded[phase][:steps])
        make(exported.folder)
        program = exported.folder / f"{solver.symbol}_example"
        reading = instructions(program, records, 0, scratch / "read.out", cold=False)
        profile = scratch / f"{phase.value}_warm.out"
        warm = (instructions(program, records, 1, profile, cold=False) - reading) / count
        memory = step_memory(exported)
        arm = memory["cortex_m7"]
        text = arm["step"]["text"] if arm and "step" in arm else None
        rows.append(
            PhaseBudget(
                config=config,
                vehicle=scenario.vehicle.name,
                phase=phase.value,
                instructions=warm,
                shares=where_it_goes(profile, exported.folder, solver.symbol),
                text_bytes=text,
                work_bytes=exported.sizes.bytes(**WORK_BYTES_32BIT),
                text_budget=target.text_bytes,
                ram_budget=target.ram_bytes,
            )
        )
    return rows


def table(rows: list[PhaseBudget]) -> str:
    """The markdown table: a row per vehicle and phase."""
    head = (
        "| vehicle (config) | phase | host instructions per warm step "
        "(discretisation / condensing / QP) | Cortex-M7 text | work arrays | within budget |\n"
        "| --- | --- | --- | --- | --- | --- |"
    )
    lines = [head]
    for r in rows:
        parts = " / ".join(f"{part_share(r.shares, p) * r.instructions / 1e6:.2f}" for p in PARTS)
        text = "-" if r.text_bytes is None else f"{r.text_bytes / 1024:.1f} KB"
        over = r.over()
        verdict = "yes" if not over else "no: " + ", ".join(over)
        lines.append(
            f"| {r.vehicle} (`{r.config}`) | {r.phase} | {r.instructions / 1e6:.3f} M ({parts}) "
            f"| {text} | {r.work_bytes / 1024:.1f} KB | {verdict} |"
        )
    budget = rows[0] if rows else None
    if budget is not None:
        lines.append(
            f"\nBudget: <= {INSTRUCTION_BUDGET / 1e6:g} M host instructions per warm step, "
            f"<= {budget.text_budget / 1024:g} KB Cortex-M7 text, "
            f"<= {budget.ram_budget / 1024:g} KB work arrays per phase."
        )
    return "\n".join(lines)


def provenance() -> str:
    """The commit measured, whether the working tree's tracked files differed from it,
    and the machine."""
    git = ["git", "-C", str(ROOT)]
    head = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=False).stdout.strip() or "unknown"  # fmt: skip
    dirty = subprocess.run([*git, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True, check=False).stdout.strip()  # fmt: skip
    cpu = platform.processor() or platform.machine()
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        names = [ln.split(":", 1)[1].strip() for ln in lscpu.splitlines() if "Model name" in ln]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    state = " (tracked files modified)" if dirty else ""
    templates = templates_dir().resolve()
    if ROOT not in templates.parents:  # an editable install of another checkout
        state += f" (C templates from {templates})"
    return f"commit {head}{state}; {cpu}, {len(os.sched_getaffinity(0))} cores"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="*", default=list(CONFIGS), help="docking scenarios")
    parser.add_argument("--steps", type=int, default=40, help="recorded steps per phase")
    parser.add_argument("--keep", type=Path, help="keep the exports and profiles here")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed")
    if missing_tools():
        print("note: arm-none-eabi-gcc missing: no Cortex-M7 text", file=sys.stderr)
    rows: list[PhaseBudget] = []
    failed = []
    with tempfile.TemporaryDirectory() as scratch:
        for n, config in enumerate(args.configs):
            folder = (args.keep or Path(scratch)) / f"{n}-{Path(config).stem}"
            folder.mkdir(parents=True, exist_ok=True)
            print(f"measuring {config}", file=sys.stderr)
            try:
                measured = measure(config, args.steps, folder)
            except Exception as exc:  # one line for it; the other configs are measured
                failed.append(f"{config}: not measured: {type(exc).__name__}: {exc}")
                print(failed[-1], file=sys.stderr)
                continue
            rows += measured
            print("\n".join(table(measured).splitlines()[2 : 2 + len(measured)]), file=sys.stderr)
    print(provenance())
    print()
    print(table(rows))
    for line in failed:
        print(f"\n{line}")
    if failed:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
