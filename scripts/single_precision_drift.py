"""The single-precision build's drift from the double build over a whole recorded mission.

Flies the scenario once with the compiled double QLPV-MPC (in process) and records every
step's inputs, per phase, in order; exports the phases twice (``target.precision`` double
and single: casadi_real float, DAQP_SINGLE_PRECISION), builds each phase's example program
for this machine and runs both on the whole recording (warm-started from step to step as
in the mission: the long phase's steps, then the short phase's from a cold start, as after
the swap). Prints per phase the largest difference of the first move's generalised force
|dtau| relative to the largest force the thrusters can make in that DOF, and of each
thruster's force relative to its limit, the difference of the whole plan, DAQP's
iterations (median, max, cold and fallback starts) and the failed steps (a status, a
non-finite answer, or a residual beyond the tolerance) of each build. Open loop: both
builds see the same inputs (the closed loop is `scripts/pil_mission.py` on the Cortex-M4F
board). Writes the figures as JSON too (``--json PATH``).

    python scripts/single_precision_drift.py [configs/paper_docking.yaml] [--json PATH]
        [--duration S]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
from pathlib import Path

import numpy as np

from uuv_casadi.codegen.compiled import compiled_solver
from uuv_casadi.codegen.example import example_outputs, make, run_example
from uuv_casadi.codegen.export import export_solvers, write_example_input
from uuv_casadi.codegen.firmware import Precision
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.formulation.signature import STEP_OUTPUTS, StepCaller, StepInputs
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE, build_phase_solvers
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.mission_loop import run_mission


class RecordingCaller(StepCaller):
    """A step's call that keeps a copy of every input it is given (the mission's record)."""

    def __init__(self, solver) -> None:
        buffered = None if solver.buffered is None else solver.buffered(solver.function)
        super().__init__(solver.function, buffered)
        self.record: list[StepInputs] = []

    def __call__(self, inputs, within=None):
        values = {}
        for i, (name, value) in enumerate(inputs.as_dict().items()):  # None: zeros (NULL)
            shape = self.function.size_in(i)
            values[name] = np.zeros(shape) if value is None else np.array(value, dtype=float)
        self.record.append(StepInputs(**values))
        return super().__call__(inputs, within)


def record_mission(scenario) -> tuple[dict, dict, object]:
    """(the solvers, their recorded step inputs per phase, the mission's result)."""
    solvers = {
        p: compiled_solver(s)
        for p, s in build_phase_solvers(scenario.vehicle, scenario.mpc).items()
    }
    callers = {}
    for phase, solver in solvers.items():
        callers[phase] = solver.__dict__["caller"] = RecordingCaller(solver)  # the cached property
    lag = scenario.vehicle.thrusters.lag if scenario.mpc.with_lag else None
    result = run_mission(scenario, MpcController(solvers, lag), ControllerKind.QLPV_MPC)
    return solvers, {p: c.record for p, c in callers.items()}, result


def _split(solver, flat: np.ndarray) -> dict[str, np.ndarray]:
    fn, out, k = solver.function, {}, 0
    for i, name in enumerate(STEP_OUTPUTS):
        n = fn.nnz_out(i)
        out[name] = flat[k : k + n].reshape(fn.size_out(i), order="F")
        k += n
    return out


def _failed(outputs: dict[str, np.ndarray]) -> bool:
    residual = float(outputs["residual"].ravel()[0])
    return not (np.all(np.isfinite(outputs["du"])) and residual <= RESIDUAL_TOLERANCE)


def drift(scenario_path: str, duration_s: float | None = None) -> dict:
    """The figures `main` prints (`duration_s`: fly only the first S seconds)."""
    scenario = load_scenario(scenario_path)
    if duration_s:
        sim = dataclasses.replace(scenario.settings.simulation, duration_s=duration_s)
        settings = dataclasses.replace(scenario.settings, simulation=sim)
        scenario = dataclasses.replace(scenario, settings=settings)
    solvers, records, result = record_mission(scenario)
    report: dict = {
        "config": scenario_path,
        "mission": {"docked": result.success, "docking_time_s": result.docking_time_s},
    }
    with tempfile.TemporaryDirectory() as scratch:
        runs: dict = {}
        for precision in Precision:
            out = Path(scratch) / precision.value
            keys = {phase: precision.value for phase in solvers}
            exported = export_solvers(solvers, out, scenario_path, keys, precision=precision)
            for phase, item in exported.items():
                path = write_example_input(item.folder, records[phase], "mission.txt")
                make(item.folder, "example")
                symbol = solvers[phase].symbol
                program = item.folder / f"{symbol}_example"
                runs[phase, precision] = (
                    example_outputs(program, path),
                    run_example(item.folder, symbol, path).iterations,
                )
    for phase, solver in solvers.items():
        problem = solver.problem
        pinv = np.asarray(problem.allocation_pinv)
        limit = np.maximum(-np.asarray(problem.thrust_lower_N), np.asarray(problem.thrust_upper_N))
        dof_limit = np.abs(np.linalg.pinv(pinv)) @ limit  # the most each DOF's force can be
        (double, it_d), (single, it_s) = (
            runs[phase, Precision.DOUBLE],
            runs[phase, Precision.SINGLE],
        )
        tau, thrust, plan, fails = 0.0, 0.0, 0.0, {Precision.DOUBLE: 0, Precision.SINGLE: 0}
        for a, b in zip(double, single, strict=True):
            oa, ob = _split(solver, a), _split(solver, b)
            fails[Precision.DOUBLE] += _failed(oa)
            fails[Precision.SINGLE] += _failed(ob)
            d_tau = ob["du"][:, 0] - oa["du"][:, 0]
            tau = max(tau, float(np.max(np.abs(d_tau) / dof_limit)))
            thrust = max(thrust, float(np.max(np.abs(pinv @ d_tau) / limit)))
            plan = max(plan, float(np.max(np.abs(ob["du"] - oa["du"]))))
        report[phase.value] = {
            "steps": len(double),
            "max_dtau_over_dof_limit": tau,
            "max_dthrust_over_thruster_limit": thrust,
            "max_dplan_N": plan,
            "iterations": {
                p.value: vars(it) for p, it in ((Precision.DOUBLE, it_d), (Precision.SINGLE, it_s))
            },
            "failed_steps": {p.value: n for p, n in fails.items()},
        }
    return report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="configs/paper_docking.yaml")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    parser.add_argument("--duration", type=float, help="fly only the first S seconds")
    args = parser.parse_args()
    report = drift(args.config, args.duration)
    for phase in ("long", "short"):
        f = report.get(phase)
        if f is None:
            continue
        it = f["iterations"]
        print(
            f"{phase:6} {f['steps']} steps: max |dtau| / DOF limit "
            f"{f['max_dtau_over_dof_limit']:.2e}, "
            f"max |dthrust| / thruster limit {f['max_dthrust_over_thruster_limit']:.2e}, "
            f"max |dplan| {f['max_dplan_N']:.2e} N or N m"
        )
        for p in ("double", "single"):
            i = it[p]
            print(
                f"       {p}: DAQP iterations median {i['median']:g}, max {i['max']:g} "
                f"(cold {i['cold']}, fallback {i['fallback']}); failed steps {f['failed_steps'][p]}"
            )
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
