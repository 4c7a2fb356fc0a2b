"""Why the short phase uses Np = 60 instead of the paper's 30: track the mother ship on the
true state (uuv_casadi.simulation.tracking), long phase to 100 s, then the short phase with
each horizon, and print the tracking error over the last 100 s.

    python scripts/horizon_study.py [configs/paper_docking.yaml]
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.tracking import tracking_run


def main(path: str = "configs/paper_docking.yaml") -> None:
    scenario = load_scenario(path)
    print("short-phase horizon  max |error| over 300-400 s: x, y, z [m], theta, psi [rad]")
    for horizon in (30, 45, 60):
        short = dataclasses.replace(scenario.mpc.phases[Phase.SHORT], horizon=horizon)
        mpc = dataclasses.replace(scenario.mpc, phases={**scenario.mpc.phases, Phase.SHORT: short})
        variant = dataclasses.replace(
            scenario, settings=dataclasses.replace(scenario.settings, mpc=mpc)
        )
        record = tracking_run(variant, build_phase_solvers(scenario.vehicle, mpc), 400.0, 100.0)
        errors = np.array(record.poses) - np.array(record.refs)
        late = np.array(record.times) > 300.0
        worst = np.abs(errors[late]).max(axis=0)
        print(
            f"  Np = {horizon:2d} ({horizon * short.dt:.1f} s)   "
            + "  ".join(f"{e:8.3f}" for e in worst)
        )


if __name__ == "__main__":
    main(*sys.argv[1:])
