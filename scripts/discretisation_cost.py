"""What the exact discretisation alone costs per phase: host instructions per call
(valgrind's callgrind), Cortex-M7 text per generated function (arm-none-eabi-gcc -O2,
the export's flags), CasADi's work array and the largest error against scipy's expm of
the whole augmented matrix, at seeded states of the scheduling range.

The phase's `discrete_model` (x, current) -> (A, B0, B1) (`formulation.condensing`, what
the step prologue calls) is generated alone, built for the host with -O3 (the export's
Makefile) and called on 16 states in turn; the instructions of 101 calls less those of 1,
over 100, are one call's. Each generated function's text is named by the CasADi function
it implements (expm_square, expm_term, ...), its instructions likewise.

    python scripts/discretisation_cost.py [configs/bluerov2_docking.yaml] [--keep DIR]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.linalg

from uuv_casadi.codegen.firmware import CORTEX_M7_FLAGS
from uuv_casadi.discretisation.hold import Hold, Method
from uuv_casadi.discretisation.split_exponential import SchedulingRange
from uuv_casadi.formulation.condensing import discrete_model
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scheduling.qlpv import build_controller_model

_STATES = 16
_FUNCTION = re.compile(r"^/\* (\w+):\(.*\n(?:.*\n)?static int (casadi_f\d+)\(", re.MULTILINE)
_COLLECTED = re.compile(r"Collected : (\d+)")
_SUFFIX = r"(?:\.(?:constprop|isra|part)[\w.]*)?"
_ANNOTATED = re.compile(r"^\s*([\d,]+) \([^)]*\)\s+\S*:(\w+?)" + _SUFFIX + r" \[")


def _states(names: tuple[str, ...], rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A state and current drawn as `split_exponential.norm_bound` draws them."""
    span = SchedulingRange()
    limits = {"u": span.speed_m_s, "v": span.speed_m_s, "w": span.speed_m_s}
    limits |= {"p": span.rate_rad_s, "q": span.rate_rad_s, "r": span.rate_rad_s}
    limits |= {"phi": span.tilt_rad, "theta": span.tilt_rad, "psi": np.pi}
    x = np.array([rng.uniform(-limits[n], limits[n]) if n in limits else 0.0 for n in names])
    current = rng.normal(size=3)
    current *= span.current_m_s * rng.uniform() / max(np.linalg.norm(current), 1e-12)
    return x, current


def _error(model, f: ca.Function, dt: float, hold: Hold, x, current) -> float:
    """Largest |(A, B0, B1) - scipy's|, relative to the largest entry (at least 1)."""
    a, b = np.asarray(model.a_matrix(x, current)), np.asarray(model.b_matrix(x))
    n, m = b.shape
    width = n + (m if hold is Hold.ZOH else 2 * m)
    big = np.zeros((width, width))
    big[:n, :n], big[:n, n : n + m] = a * dt, b * dt
    if hold is Hold.FOH:
        big[n : n + m, n + m :] = np.eye(m)
    top = scipy.linalg.expm(big)[:n]
    gamma2 = top[:, n + m :] if hold is Hold.FOH else np.zeros((n, m))
    ref = np.hstack([top[:, :n], top[:, n : n + m] - gamma2, gamma2])
    got = np.hstack([np.asarray(ca.DM(v)) for v in f(x, current)])
    return float(np.abs(ref - got).max() / max(1.0, np.abs(ref).max()))


def _main_c(name: str, samples: list[tuple[np.ndarray, np.ndarray]], f: ca.Function) -> str:
    values = ",".join(repr(float(v)) for x, c in samples for v in (*x, *c))
    stride = f.nnz_in(0) + f.nnz_in(1)
    outs = ", ".join(f"o{i}[{f.nnz_out(i)}]" for i in range(3))
    return f"""#include <stdlib.h>
#include "{name}.h"
static const casadi_real X[] = {{{values}}};
static casadi_real w[{f.sz_w() + 1}], {outs}, sum;
static casadi_int iw[{f.sz_iw() + 1}];
static const casadi_real* arg[{f.sz_arg()}];
static casadi_real* res[{f.sz_res()}];
int main(int argc, char** argv) {{
  int reps = argc > 1 ? atoi(argv[1]) : 1;
  for (int r = 0; r < reps; ++r) {{
    arg[0] = X + (r % {len(samples)}) * {stride}, arg[1] = arg[0] + {f.nnz_in(0)};
    res[0] = o0, res[1] = o1, res[2] = o2;
    if (discrete_model(arg, res, iw, w, 0)) return 1;
    sum += o0[r % {f.nnz_out(0)}];
  }}
  return sum != sum;
}}
"""


def _callgrind(program: Path, reps: int, out: Path) -> int:
    proc = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(program), str(reps)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return int(_COLLECTED.search(proc.stderr).group(1))


def measure(model, spec, folder: Path, samples) -> dict:
    """One phase's figures (module docstring)."""
    f = discrete_model(model, spec)
    name = f"dm_{spec.dt:g}".replace(".", "_")
    generator = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    generator.add(f)
    generator.generate(f"{folder}/")
    source = folder / f"{name}.c"
    (folder / f"main_{name}.c").write_text(_main_c(name, samples, f))
    program = folder / f"run_{name}"
    subprocess.run(
        ["gcc", "-std=c99", "-O3", f"-I{folder}", str(source), str(folder / f"main_{name}.c"),
         "-lm", "-o", str(program)], check=True,
    )  # fmt: skip
    one = _callgrind(program, 1, folder / "one.out")
    profile = folder / f"{name}.out"
    per_call = (_callgrind(program, 101, profile) - one) / 100
    names = {f"{name}_{fn.removeprefix('casadi_')}": kernel for kernel, fn in
             _FUNCTION.findall(source.read_text())}  # fmt: skip
    names["discrete_model"] = "discrete_model"
    annotated = subprocess.run(
        ["callgrind_annotate", "--threshold=100", str(profile)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    instructions: dict[str, float] = {}
    for line in annotated.splitlines():
        if (m := _ANNOTATED.match(line)) and m[2] in names:
            kernel = names[m[2]]
            instructions[kernel] = instructions.get(kernel, 0) + int(m[1].replace(",", "")) / 101
    obj = folder / f"{name}.o"
    subprocess.run(["arm-none-eabi-gcc", *CORTEX_M7_FLAGS, "-c", str(source), "-o", str(obj)],
                   check=True)  # fmt: skip
    sections = subprocess.run(
        ["arm-none-eabi-size", "-A", str(obj)], capture_output=True, text=True, check=True
    ).stdout
    text: dict[str, int] = {}
    total = 0
    for line in sections.splitlines():
        parts = line.split()
        kept = len(parts) >= 2 and parts[1].isdigit()
        if not kept or not parts[0].startswith((".text", ".rodata")):
            continue
        size = int(parts[1])
        total += size
        symbol = re.sub(r"\.(constprop|isra|part)[\w.]*$", "", parts[0].split(".", 2)[-1])
        kernel = names.get(symbol, "(helpers, sparsity patterns and constants)")
        text[kernel] = text.get(kernel, 0) + size
    error = max(_error(model, f, spec.dt, spec.hold, x, c) for x, c in samples)
    return {"instructions": per_call, "per_kernel": instructions, "text": total,
            "text_per_kernel": text, "sz_w": int(f.sz_w()), "error": error}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="configs/bluerov2_docking.yaml")
    parser.add_argument("--keep", type=Path, help="keep the generated C and profiles here")
    args = parser.parse_args()
    missing = [t for t in ("valgrind", "gcc", "arm-none-eabi-gcc") if shutil.which(t) is None]
    if missing:
        raise SystemExit(f"{', '.join(missing)} not installed")
    scenario = load_scenario(args.config)
    mpc = scenario.mpc
    model = build_controller_model(scenario.vehicle, mpc.restoring_variant, mpc.with_lag)
    rng = np.random.default_rng(0)
    samples = [_states(model.layout.names, rng) for _ in range(_STATES)]
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.keep or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for phase, spec in mpc.phases.items():
            if spec.discretisation is not Method.EXACT:
                print(f"{phase.value:5} flies {spec.discretisation.value}: nothing to measure")
                continue
            r = measure(model, spec, folder, samples)
            print(
                f"{phase.value:5} {r['instructions'] / 1e3:.1f} k host instructions per call, "
                f"Cortex-M7 text {r['text'] / 1024:.1f} KB, sz_w {r['sz_w'] * 8} B, "
                f"error vs scipy {r['error']:.1e} ({spec.hold.value}, dt {spec.dt:g} s)"
            )
            for kernel, size in sorted(r["text_per_kernel"].items(), key=lambda kv: -kv[1]):
                count = r["per_kernel"].get(kernel)
                shown = "" if count is None else f", {count / 1e3:.1f} k instructions"
                print(f"      {kernel}: {size / 1024:.1f} KB{shown}")


if __name__ == "__main__":
    main()
