"""Instructions per MPC step of the exported C (valgrind's callgrind): a figure that does not
depend on what else the machine is doing.

Each phase is exported, built with its Makefile and run on the benchmark's recorded
closed-loop inputs (`uuv-casadi bench`'s recording, cached): once reading the records
only, then solving each record once, warm (each QP from the last one's working set, as in
the mission) and cold (``-c``: every QP from scratch). The difference over the records is
the cost of one step without the file parsing. The warm profile is then split by where
the instructions go: the condensing kernels over the horizon, the LDP rows (M = A R^-1),
DAQP itself, post's recursion and checks, and the step's own C (the horizon loop, the
Hessian, its factor and inverse, the glue).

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
_FUNCTION = re.compile(r"^/\* (\w+):\(.*\n(?:.*\n)?static int (casadi_f\d+)\(", re.MULTILINE)
_COST = re.compile(r"^\s*([\d,]+) \([^)]*\)\s+\S*:(\w+?)(?:\.\S+)? \[(.+)\]$", re.MULTILINE)
_GROUPS = (
    ("condensing kernels", ("prologue", "output_row", "free_response", "lag", "gradient",
                            "soft_rows", "thrust_bounds", "constants")),
    ("LDP rows", ("ldp_row",)),
    ("post", ("post", "rollout", "discrete_model")),
)  # fmt: skip


def where_it_goes(profile: Path, folder: Path, symbol: str) -> dict[str, float]:
    """Shares of the step's own instructions (libc's file parsing and main excluded)."""
    parts = (folder / f"{symbol}_parts.c").read_text()
    names = {
        f"{symbol}_parts_{f.removeprefix('casadi_')}": name for name, f in _FUNCTION.findall(parts)
    }
    daqp = {
        m.group(1)
        for src in (folder.parent / "daqp" / "src").glob("*.c")
        for m in re.finditer(r"^\w[\w\s\*]*?\b(\w+)\s*\([^;]*$", src.read_text(), re.M)
    }
    text = subprocess.run(
        ["callgrind_annotate", "--threshold=100", str(profile)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    totals: dict[str, float] = {}
    for count, function, binary in _COST.findall(text):
        if "libc" in binary or "ld-linux" in binary or function == "main":
            continue
        name = names.get(function, function)
        group = "DAQP" if function in daqp else "the step's C (loop, factor, glue)"
        for label, keys in _GROUPS:
            if any(k in name for k in keys):
                group = label
        totals[group] = totals.get(group, 0.0) + int(count.replace(",", ""))
    whole = sum(totals.values())
    return {group: value / whole for group, value in sorted(totals.items(), key=lambda x: -x[1])}


def instructions(program: Path, records: Path, reps: int, out: Path, cold: bool) -> int:
    """Total instructions of one run of the example program under callgrind."""
    subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(program),
         *(["-c"] if cold else []), str(records), str(reps)],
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
            reading = instructions(program, records, 0, Path(tmp) / "read.out", cold=False)
            per_step = {}
            for mode in ("cold", "warm"):
                profile = Path(tmp) / f"{mode}.out"
                total = instructions(program, records, 1, profile, cold=mode == "cold")
                per_step[mode] = (total - reading) / len(steps)
            print(
                f"{phase.value:5} {per_step['warm'] / 1e6:.3f} M instructions per step warm, "
                f"{per_step['cold'] / 1e6:.3f} M cold ({len(steps)} recorded steps; "
                f"sz_w = {exported.sizes.w * 8} B)"
            )
            shares = where_it_goes(Path(tmp) / "warm.out", exported.folder, solver.symbol)
            print("      " + ", ".join(f"{g} {100 * v:.0f} %" for g, v in shares.items()))


if __name__ == "__main__":
    main()
