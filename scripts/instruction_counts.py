"""Instructions per MPC step of the exported C (valgrind's callgrind): a figure that does not
depend on what else the machine is doing.

Each phase is exported, built with its Makefile and run on the benchmark's recorded
closed-loop inputs (`uuv-casadi bench`'s recording, cached) twice, with 1 and with 11
repetitions per record; the difference over 10 x records calls is the cost of one step
without the file parsing.

    python scripts/instruction_counts.py [configs/paper_docking.yaml] [--steps N]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from uuv_casadi.bench import recorded_inputs
from uuv_casadi.codegen.compiled import solver_key
from uuv_casadi.codegen.example import make
from uuv_casadi.codegen.export import export_solvers, write_example_input
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.scenario import load_scenario

_TOTAL = re.compile(r"^summary:\s*(\d+)", re.MULTILINE)


def instructions(program: Path, records: Path, reps: int, out: Path) -> int:
    """Total instructions of one run of the example program under callgrind."""
    subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(program),
         str(records), str(reps)],
        check=True, capture_output=True, cwd=program.parent,
    )  # fmt: skip
    return int(_TOTAL.search(out.read_text()).group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="configs/paper_docking.yaml")
    parser.add_argument("--steps", type=int, default=40, help="recorded steps per phase")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed")
    scenario = load_scenario(args.config)
    solvers = build_phase_solvers(scenario.vehicle, scenario.mpc)
    recorded = recorded_inputs(scenario, solvers)
    with tempfile.TemporaryDirectory() as tmp:
        keys = {phase: solver_key(solver) for phase, solver in solvers.items()}
        folders = export_solvers(solvers, Path(tmp), args.config, keys)
        for phase, solver in solvers.items():
            exported = folders[phase]
            steps = recorded[phase][: args.steps]
            records = write_example_input(exported.folder, steps, "records.txt")
            make(exported.folder)
            program = exported.folder / f"{solver.symbol}_example"
            once = instructions(program, records, 1, Path(tmp) / "once.out")
            more = instructions(program, records, 11, Path(tmp) / "more.out")
            per_step = (more - once) / (10 * len(steps))
            print(
                f"{phase.value:5} {per_step / 1e6:.3f} M instructions per step "
                f"({len(steps)} recorded steps; sz_w = {exported.sizes['sz_w'] * 8} B)"
            )


if __name__ == "__main__":
    main()
