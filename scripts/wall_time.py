"""Wall time of a full-length (1200 s) qlpv_mpc run of the paper scenario.

The approach height is raised above the descent band (hover_offset_m = 5 m), so the UUV
tracks the mother ship for the whole duration instead of docking after ~430 s.

    python scripts/wall_time.py [configs/paper_docking.yaml] [--record] [--duration S]

With --record the run also writes its MCAP log (`fieldlog.recorder`, to a temporary file):
the difference is what recording costs. The CPU time is this process's (the log's writer
runs in its own): steadier than the wall time on a shared machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.fieldlog.recorder import McapRecorder
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller


def main(
    path: str = "configs/paper_docking.yaml", record: bool = False, duration_s: float | None = None
) -> None:
    scenario = load_scenario(path)
    mission = dataclasses.replace(scenario.settings.mission, hover_offset_m=5.0)
    simulation = scenario.settings.simulation
    if duration_s is not None:  # a shorter run, e.g. under valgrind
        simulation = dataclasses.replace(simulation, duration_s=duration_s)
    settings = dataclasses.replace(scenario.settings, mission=mission, simulation=simulation)
    scenario = dataclasses.replace(scenario, settings=settings)
    kind = ControllerKind.QLPV_MPC
    controller = build_controller(scenario, kind)  # compiles (cached) before timing
    folder = tempfile.TemporaryDirectory()
    recorder = (
        McapRecorder(Path(folder.name) / "run.mcap", scenario, kind.value, 0) if record else None
    )
    started, cpu = time.perf_counter(), time.process_time()
    result = run_mission(scenario, controller, kind, observer=recorder)
    if recorder is not None:
        recorder.close()
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    folder.cleanup()
    simulated = result.rows[-1]["t"] if result.rows else 0.0
    print(
        f"simulated {simulated:.0f} s in {wall:.1f} s wall time ({cpu:.1f} s CPU in this process) "
        f"({simulated / wall:.0f}x real time), {len(result.rows)} control steps, "
        f"outcome: {result.failure_cause or 'docked'}" + (", recorded" if record else "")
    )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="configs/paper_docking.yaml")
    parser.add_argument("--record", action="store_true", help="also write the MCAP log")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds")
    args = parser.parse_args()
    main(args.config, args.record, args.duration)
