"""Instructions per MPC step of the exported C (valgrind's callgrind): a figure that does not
depend on what else the machine is doing.

Each phase is exported, built with its Makefile and run on the benchmark's recorded
closed-loop inputs (`uuv-casadi bench`'s recording, cached): once reading the records
only, then solving each record once, warm (each QP from the last one's working set, as in
the mission) and cold (``-c``: every QP from scratch). The difference over the records is
the cost of one step without the file parsing. The warm profile is then split by where
the instructions go: the discretisation (the step prologue: the model's A, B0, B1 at the
measured state), the condensing (its kernels over the horizon and the LDP rows M = A R^-1),
the QP (DAQP itself), post's recursion and checks, and the glue (the step's own C: the
horizon loop, the Hessian's factor and inverse, copies); CasADi's helpers and libc's
memset count for the part that calls them.

    python scripts/instruction_counts.py [configs/paper_docking.yaml] [--steps N] [--keep DIR]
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
_TREE = re.compile(
    r"^\s*([\d,]+) \([^)]*\)\s+([<*])\s+\S*:([\w.]+?)(?:\.(?:constprop|isra|part|cold)[\w.]*)?"
    r"(?: \([\d,]+x\))? \[(.+)\]$"
)
#: What each part of the step is, by the names of its functions (first match wins).
_GROUPS = (
    ("discretisation (the step prologue)", ("prologue", "discrete_model")),
    ("condensing", ("output_row", "input_response", "free_response", "lag", "gradient", "soft_rows",
                    "thrust_bounds", "constants", "ldp_row")),
    ("post (recursion, checks)", ("post", "rollout")),
)  # fmt: skip
_QP, _GLUE = "QP (DAQP)", "glue (the step's C: loop, factor, copies)"


def _call_tree(text: str) -> tuple[dict[str, int], dict[str, dict[str, int]]]:
    """callgrind_annotate --tree=caller: each function's own instructions and, per caller,
    the instructions of its calls from there."""
    own: dict[str, int] = {}
    callers: dict[str, dict[str, int]] = {}
    pending: dict[str, int] = {}
    for line in text.splitlines():
        match = _TREE.match(line)
        if match is None:
            pending = {} if not line.strip() else pending
            continue
        count, kind, function = int(match.group(1).replace(",", "")), match[2], match[3]
        if kind == "<":
            pending[function] = pending.get(function, 0) + count
        else:
            own[function] = own.get(function, 0) + count
            for caller, cost in pending.items():
                callers.setdefault(function, {})[caller] = (
                    callers.get(function, {}).get(caller, 0) + cost
                )
            pending = {}
    return own, callers


def where_it_goes(profile: Path, folder: Path, symbol: str) -> dict[str, float]:
    """Shares of the step's instructions by part: a function named as a part of the step
    (`_GROUPS`; DAQP's sources; the step's own C) is that part, and any other (CasADi's
    helpers, libc's memset) counts for the parts that call it, in proportion to its calls'
    instructions from each; what only the example's main reaches (file parsing) is left
    out."""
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
        ["callgrind_annotate", "--tree=caller", "--threshold=100", str(profile)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    own, callers = _call_tree(text)

    def named(function: str) -> str | None:
        name = names.get(function, function)
        for label, keys in _GROUPS:
            if any(k in name for k in keys):
                return label
        if function in daqp:
            return _QP
        if function.startswith(symbol) and not function.startswith(f"{symbol}_parts_"):
            return _GLUE  # the step's own C (the parts' helpers count for their callers)
        return None

    def shares(function: str, seen: frozenset[str]) -> dict[str, float]:
        group = named(function)
        if group is not None:
            return {group: 1.0}
        calls = callers.get(function, {})
        total = sum(calls.values())
        out: dict[str, float] = {}
        if function == "main" or function in seen or total == 0:
            return out
        for caller, cost in calls.items():
            for g, v in shares(caller, seen | {function}).items():
                out[g] = out.get(g, 0.0) + v * cost / total
        return out

    totals: dict[str, float] = {}
    for function, count in own.items():
        for group, share in shares(function, frozenset()).items():
            totals[group] = totals.get(group, 0.0) + share * count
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
    parser.add_argument("--keep", type=Path, help="keep the exports and profiles here")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed")
    scenario = load_scenario(args.config)
    solvers = build_phase_solvers(scenario.vehicle, scenario.mpc)
    recorded = recorded_inputs(scenario, solvers)
    with tempfile.TemporaryDirectory() as scratch:
        tmp = args.keep or Path(scratch)
        tmp.mkdir(parents=True, exist_ok=True)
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
                profile = Path(tmp) / f"{phase.value}_{mode}.out"
                total = instructions(program, records, 1, profile, cold=mode == "cold")
                per_step[mode] = (total - reading) / len(steps)
            print(
                f"{phase.value:5} {per_step['warm'] / 1e6:.3f} M instructions per step warm, "
                f"{per_step['cold'] / 1e6:.3f} M cold ({len(steps)} recorded steps; "
                f"sz_w = {exported.sizes.w * 8} B)"
            )
            shares = where_it_goes(
                Path(tmp) / f"{phase.value}_warm.out", exported.folder, solver.symbol
            )
            warm = per_step["warm"]
            print(
                "      "
                + ", ".join(
                    f"{g} {v * warm / 1e6:.2f} M ({100 * v:.0f} %)" for g, v in shares.items()
                )
            )


if __name__ == "__main__":
    main()
