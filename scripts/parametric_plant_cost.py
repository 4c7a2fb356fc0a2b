"""What one compiled plant per model-error draw costs against one parametric plant for all.

For the first N trials of a campaign with ``model_error``, in one process and a fresh
build folder: (a) each draw's own plant, compiled as before the parametric plant
(`build_plant(truth)` under a cache name per draw), for the grids of every phase's control
period; (b) the parametric plant (`plant_truth.flown_plant`): compiled for the first draw,
then found; (c) a flight's plant cost, the seconds per simulated second of one grid call
per control period, own and parametric plant alike. Prints one line each.

    python scripts/parametric_plant_cost.py configs/robustness/model_error_table3.yaml 3
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("trials", type=int, nargs="?", default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="plant-cost-") as build:
        os.environ["UUV_CASADI_BUILD_DIR"] = build  # fresh: every compile is measured
        return measure(args.config, args.trials)


def measure(config: Path, count: int) -> int:
    """Print the three lines of the module docstring for `count` trials of `config`."""
    from uuv_casadi.campaign.trials import replay_scenario
    from uuv_casadi.model.plant import build_plant
    from uuv_casadi.scenario import load_scenario
    from uuv_casadi.scenario.plant_truth import flown_plant
    from uuv_casadi.simulation.mission_loop import sensor_ticks
    from uuv_casadi.simulation.plant_integrator import PlantIntegrator
    from uuv_casadi.simulation.tracking import initial_state

    base = load_scenario(config)
    sim = base.settings.simulation
    periods = sorted({spec.dt for spec in base.settings.mpc.phases.values()})
    grids = [(dt, sensor_ticks(dt, sim.sensor_tick_s)) for dt in periods]
    trials = [replay_scenario(base, i)[0] for i in range(count)]

    def compile_grids(integrator: PlantIntegrator) -> float:
        started = time.perf_counter()
        for dt, outputs in grids:
            integrator.grid_function(dt, outputs)
        return time.perf_counter() - started

    own, shared, integrators = [], [], []
    for i, trial in enumerate(trials):
        truth = trial.plant
        plant = build_plant(truth.vehicle, trial.vehicle, truth.dead_band_N)
        integrator = PlantIntegrator(plant, sim.plant_step_s, True, f"own draw {i}")
        own.append(compile_grids(integrator))
        parametric, name = flown_plant(trial)
        shared_integrator = PlantIntegrator(parametric, sim.plant_step_s, True, name)
        shared.append(compile_grids(shared_integrator))
        integrators.append((integrator, shared_integrator))
    print(f"grids (dt s, outputs): {grids}")
    print("own plant per draw, compile [s]: " + ", ".join(f"{t:.2f}" for t in own))
    print("parametric plant, compile [s]:   " + ", ".join(f"{t:.2f}" for t in shared))
    dt, outputs = grids[-1]
    x = initial_state(integrators[0][0].plant, sim.uuv_start, np.zeros(3))
    command = np.full(integrators[0][0].plant.n_thrusters, 20.0)
    costs = {"own": [], "parametric": []}
    for _ in range(3):  # interleaved, the fastest of three
        for label, integrator in zip(costs, integrators[0], strict=True):
            started = time.perf_counter()
            for _ in range(400):
                integrator.advance_grid(x, command, command, np.zeros(3), dt, outputs)
            costs[label].append((time.perf_counter() - started) / (400 * dt))
    print(
        "flight's plant [s per simulated s]: "
        + ", ".join(f"{k} {min(v) * 1e3:.3f} ms" for k, v in costs.items())
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
