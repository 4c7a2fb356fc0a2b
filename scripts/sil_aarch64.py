"""The paper mission flown by the aarch64 build of `uuv_sil`, under qemu-aarch64.

Builds the controller runtime of the scenario's export with `aarch64-linux-gnu-gcc
-static` (the same sources `uuv-casadi codegen` writes), starts it under `qemu-aarch64`
and flies the mission with it through the SIL protocol; prints the outcome, the metrics
that matter and the round-trip latency per step (emulated CPU: slow, but the numbers are
the ARM build's).

    python scripts/sil_aarch64.py [configs/paper_docking.yaml] [--duration S]
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
from pathlib import Path

import numpy as np

from uuv_casadi.codegen.controller_export import sil_program
from uuv_casadi.codegen.example import make
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.controller.sil import SilController
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.mission_loop import run_mission

CROSS = ("aarch64-linux-gnu-gcc", "qemu-aarch64")


def aarch64_program(host_program: Path) -> Path:
    """The aarch64 twin of a host `uuv_sil` (built next to it, in a copy of its export)."""
    export = host_program.parents[1]
    cross = export.parent / f"{export.name}-aarch64"
    program = cross / "controller" / "uuv_sil"
    if not program.is_file():
        shutil.rmtree(cross, ignore_errors=True)
        shutil.copytree(export, cross, ignore=shutil.ignore_patterns("*.o", "*.a", "obj"))
        (cross / "controller" / "uuv_sil").unlink(missing_ok=True)
        env = {"CC": CROSS[0], "AR": "aarch64-linux-gnu-ar", "LDFLAGS": "-static"}
        make(cross / "controller", "uuv_sil", env=env)
    return program


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="configs/paper_docking.yaml")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds")
    args = parser.parse_args()
    missing = [tool for tool in CROSS if shutil.which(tool) is None]
    if missing:
        raise SystemExit(f"needs {', '.join(missing)} on PATH")
    scenario = load_scenario(args.config)
    if args.duration:
        sim = dataclasses.replace(scenario.settings.simulation, duration_s=args.duration)
        scenario = dataclasses.replace(
            scenario, settings=dataclasses.replace(scenario.settings, simulation=sim)
        )
    solvers = build_phase_solvers(scenario.vehicle, scenario.mpc)
    host = sil_program(
        solvers, scenario.vehicle, scenario.mpc.with_lag, args.config, with_sources=True
    )
    program = aarch64_program(host)
    controller = SilController(program, tuple(solvers), runner=("qemu-aarch64",), timeout_s=30.0)
    try:
        result = run_mission(scenario, controller, ControllerKind.SIL)
    finally:
        controller.close()
    trips, solves = np.array(controller.round_trip_ms), np.array(controller.solve_ms)
    outcome = "docked" if result.success else result.failure_cause
    print(f"aarch64 uuv_sil under qemu-aarch64: {outcome} at {result.rows[-1]['t']:.2f} s, "
          f"{len(trips)} steps, {result.solver_failures} solver failures")  # fmt: skip
    print(f"round trip per step: median {np.median(trips):.2f} ms, p99 "
          f"{np.percentile(trips, 99):.2f} ms; solve (emulated): median "
          f"{np.median(solves):.2f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
