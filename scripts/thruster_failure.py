"""Docking with one thruster failed in the close-range phase, with and without the
onboard re-allocation (`mission.thruster_health`): the docked rate of each, with Wilson
intervals, and each trial's row.

Trial i draws (from --seed) a unit of the vehicle, a time uniform in --window [s] (the
close-range phase of the config's own run: the optical stage begins at ~21 s and the
BlueROV2 Heavy docks at ~115 s without faults) and a run seed, and flies the config's
controller with ``faults: [{t_s, thruster, kind: stop}]`` twice: with
``controllers.fault_detection`` as configured (on by default: detect, re-allocate, abort
if a DOF is lost) and with ``enabled: false`` (the nominal allocation flown to the end).
Runs go to --workers processes; each is the mission loop alone (no plots, no files).

    python scripts/thruster_failure.py configs/bluerov2_docking.yaml --trials 20 \\
        --window 25 100 --out runs/thruster_failure
    python scripts/thruster_failure.py configs/paper_docking.yaml --at 60 --duration 400 \\
        --out runs/thruster_failure_paper
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from uuv_casadi.campaign.summary import wilson_interval
from uuv_casadi.scenario import load_scenario

_FIELDS = (
    "trial", "reconfigure", "seed", "unit", "t_s", "docked", "failure_cause", "detected_s",
    "latency_s", "declared", "lost_dofs", "docking_time_s",
)  # fmt: skip


def _trials(
    config: Path, trials: int, window: tuple[float, float], seed: int, at: float | None
) -> list[dict]:
    """Each trial's unit, fault time [s] and run seed (`at`: every unit in turn at that
    time, on the config's own seed)."""
    units = [unit.name for unit in load_scenario(config).vehicle.thrusters.units]
    if at is not None:
        own = load_scenario(config).settings.simulation.seed
        return [{"trial": i, "unit": u, "t_s": at, "seed": own} for i, u in enumerate(units)]
    rng = np.random.default_rng(seed)
    return [
        {
            "trial": i,
            "unit": units[int(rng.integers(len(units)))],
            "t_s": round(float(rng.uniform(*window)), 2),
            "seed": int(rng.integers(2**31)),
        }
        for i in range(trials)
    ]


def _fly(config: str, trial: dict, reconfigure: bool, folder: str, duration: float | None) -> dict:
    """One run: the config with the trial's stop fault, detection on or off (`duration`:
    the run's length [s] instead of the config's)."""
    from uuv_casadi.simulation.mission_loop import run_mission
    from uuv_casadi.simulation.registry import build_controller

    path = Path(folder) / f"trial{trial['trial']}_{int(reconfigure)}.yaml"
    path.write_text(
        f"schema: 2\nbase: {Path(config).resolve()}\n"
        + (f"simulation: {{duration_s: {duration}}}\n" if duration else "")
        + ("" if reconfigure else "controllers:\n  fault_detection: {enabled: false}\n")
        + f"faults:\n  - {{t_s: {trial['t_s']}, thruster: {trial['unit']}, kind: stop}}\n"
    )
    scenario = load_scenario(path)
    kind = scenario.settings.controllers.default
    controller = build_controller(scenario, kind)
    try:
        result = run_mission(scenario, controller, kind, seed=trial["seed"])
    finally:
        controller.close()
    fired = next((e["t"] for e in result.events if e["kind"] == "fault"), None)
    units = [e["unit"] for e in result.events if e["kind"] == "thruster_failed"]
    declared = next((e for e in result.events if e["kind"] == "thruster_failed"), None)
    abort = next((e for e in result.events if e["kind"] == "abort"), None)
    detected = None if declared is None else declared["t"]
    return {
        **trial,
        "reconfigure": reconfigure,
        "docked": bool(result.success),
        "failure_cause": "" if result.success else str(result.failure_cause),
        "detected_s": detected,
        "latency_s": None if detected is None or fired is None else round(detected - fired, 3),
        "declared": " ".join(units),  # every unit declared failed (a healthy one: false)
        "lost_dofs": "" if abort is None else " ".join(abort["lost_dofs"]),
        "docking_time_s": result.docking_time_s,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--window", type=float, nargs=2, default=(25.0, 100.0))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--at", type=float, help="each unit in turn at this time [s] instead")
    parser.add_argument("--duration", type=float, help="each run's length [s] (the config's)")
    parser.add_argument("--out", type=Path, default=Path("runs/thruster_failure"))
    args = parser.parse_args()
    trials = _trials(args.config, args.trials, tuple(args.window), args.seed, args.at)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as folder, ProcessPoolExecutor(args.workers) as pool:
        jobs = [
            pool.submit(_fly, str(args.config), trial, reconfigure, folder, args.duration)
            for trial in trials
            for reconfigure in (True, False)
        ]
        rows = [job.result() for job in jobs]
    with (args.out / "trials.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    when = f"t = {args.at:g} s" if args.at is not None else f"t in {list(args.window)} s"
    print(f"{args.config}: one unit stopped at {when}, {len(trials)} trials")
    print("| allocation | docked | 95 % Wilson | failure causes | detection latency [s] |")
    print("|---|---|---|---|---|")
    for reconfigure in (True, False):
        mine = [r for r in rows if r["reconfigure"] is reconfigure]
        docked = sum(r["docked"] for r in mine)
        lo, hi = wilson_interval(docked, len(mine))
        causes: dict[str, int] = {}
        for r in mine:
            if not r["docked"]:
                causes[r["failure_cause"]] = causes.get(r["failure_cause"], 0) + 1
        lat = [r["latency_s"] for r in mine if r["latency_s"] is not None]
        false = sum(r["declared"] not in ("", r["unit"]) for r in mine)
        latency = f"{min(lat):.2f} .. {max(lat):.2f} ({len(lat)} declared)" if lat else "-"
        latency += f", {false} with a healthy unit declared" if lat else ""
        name = "re-allocated (detector on)" if reconfigure else "nominal (detector off)"
        said = ", ".join(f"{k} {v}" for k, v in sorted(causes.items())) or "-"
        print(f"| {name} | {docked}/{len(mine)} | [{lo:.2f}, {hi:.2f}] | {said} | {latency} |")
    print(f"rows: {args.out / 'trials.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
