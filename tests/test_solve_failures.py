"""Why a step failed: each failed step's `SolveStatus` from what the solver and the model
say, one event per run of consecutive failures, metrics.json's counts per status and first
failure, and issue 34's RexROV2 lag (100 rad/s at 0.25 s): `exact` is now accurate for it
(an old file's `exact_substeps` is noted, not needed); the unstable series flown anyway
fails as non_finite_qp."""

from __future__ import annotations

import dataclasses
import re

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from uuv_casadi.codegen.abi import RuntimeStatus
from uuv_casadi.codegen.export import example_inputs
from uuv_casadi.controller.interface import Command, ControllerKind, Measurement, Reference
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.controller.step_diagnosis import SolveStatus, diagnose, runtime_status
from uuv_casadi.discretisation.hold import Hold, Method
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.metrics.docking import solver_failure_metrics
from uuv_casadi.migrations import ConfigDeprecationWarning
from uuv_casadi.model.params import RpmLag
from uuv_casadi.reporting import mission_metrics
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scheduling.qlpv import build_controller_model
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller
from uuv_casadi.simulation.solver_faults import SolverFaults

from .conftest import VEHICLE_FILE, scenario_variant, short_paper_scenario, tiny_solvers

#: issue 34's RexROV2 lag: a first-order pole at -100 1/s.
FAST_LAG = RpmLag(time_constant_s=0.01)


def _fast_lag_vehicle(tmp_path):
    """The paper vehicle with the 100 rad/s first-order lag, beside its scenario."""
    text = VEHICLE_FILE.read_text()
    text, n = re.subn(r"  lag:.*\n(    .*\n)+", "  lag: {time_constant_s: 0.01}\n", text, count=1)
    assert n == 1
    path = tmp_path / "fast_lag.yaml"
    path.write_text(text)
    return path


def _exact_variant(tmp_path, substeps: int | None):
    def edit(data):
        for spec in data["mpc"]["phases"].values():
            spec["discretisation"] = "exact"
            if substeps is not None:
                spec["exact_substeps"] = substeps

    path = scenario_variant(tmp_path, edit)
    path.write_text(path.read_text().replace(str(VEHICLE_FILE), str(_fast_lag_vehicle(tmp_path))))
    return path


def _controller(vehicle, mpc, method: Method = Method.EXACT, **phase) -> MpcController:
    """An MPC on `vehicle` with every phase discretised by `method`, built without the
    scenario's load checks (what a scenario refused at load would fly)."""
    phases = {
        p: dataclasses.replace(s, discretisation=method, **phase) for p, s in mpc.phases.items()
    }
    solvers = build_phase_solvers(vehicle, dataclasses.replace(mpc, phases=phases))
    return MpcController(solvers, vehicle.thrusters.lag, Phase.LONG)


def test_exact_on_the_fast_lag_loads_and_its_lag_block_is_scipys(tmp_path):
    """The 100 rad/s lag at 0.25 s (unstable for the former 8-substep RK4: gain 53.7)
    loads with `exact`; an old file's `exact_substeps: 16` is one deprecation line; the
    step's own prologue's lag block is scipy's expm to 1e-12."""
    scenario = load_scenario(_exact_variant(tmp_path, None))
    with pytest.warns(ConfigDeprecationWarning, match=r"exact_substeps: no longer used"):
        load_scenario(_exact_variant(tmp_path, 16))
    vehicle = dataclasses.replace(
        scenario.vehicle, thrusters=dataclasses.replace(scenario.vehicle.thrusters, lag=FAST_LAG)
    )
    model = build_controller_model(vehicle, scenario.mpc.restoring_variant, True)
    controller = _controller(vehicle, scenario.mpc, horizon=5, moves=2)
    solver = controller.solvers[Phase.LONG]
    lag = slice(controller.control.state.size, None)
    values = example_inputs(solver, 3)[1].as_dict()
    names = ("x", "x_prev", "u_start", "u_end", "d_prev", "d_gain", "current")
    a = np.asarray(ca.DM(solver.problem.kernels.prologue(*(values[k] for k in names))[0]))
    a_cont = np.asarray(model.a_matrix(values["x"], values["current"]))
    truth = scipy.linalg.expm(a_cont[lag, lag] * 0.25)
    assert np.abs(a[lag, lag] - truth).max() < 1e-12


def test_the_unstable_series_flown_anyway_fails_as_non_finite_qp(scenario):
    """Built past the load check, the truncated series on the fast lag (gain |1 + z +
    z^2/2| = 288 at z = -25) grows beyond any sane QP over the paper horizon: every step
    fails, and says so."""
    vehicle = dataclasses.replace(
        scenario.vehicle, thrusters=dataclasses.replace(scenario.vehicle.thrusters, lag=FAST_LAG)
    )
    controller = _controller(vehicle, scenario.mpc, Method.SERIES)
    inputs = example_inputs(controller.solvers[Phase.LONG], 3)[1]
    n = controller.control.state.size
    measurement = Measurement(np.asarray(inputs.x)[:n])
    reference = Reference(
        np.asarray(inputs.ref), np.asarray(inputs.depth_limit).ravel(), float(inputs.psi_ms)
    )
    commands = [controller.step(measurement, reference) for _ in range(3)]
    assert [(c.ok, c.status) for c in commands] == [(False, "non_finite_qp")] * 3


@pytest.fixture(scope="module")
def tiny(scenario):
    return tiny_solvers(scenario)


def _with(solver, **changes):
    """`solver` with parts of its condensed QP replaced (`qp_data` or `prologue`)."""
    problem = solver.problem
    if "qp_data" in changes:
        parts = dataclasses.replace(problem.qp_parts, qp_data=changes["qp_data"])
        problem = dataclasses.replace(problem, qp_parts=parts)
    if "prologue" in changes:
        kernels = dataclasses.replace(problem.kernels, prologue=changes["prologue"])
        problem = dataclasses.replace(problem, kernels=kernels)
    return dataclasses.replace(solver, problem=problem)


def _wrapped(fn: ca.Function, change) -> ca.Function:
    """`fn` with its outputs passed through `change(list of MX) -> list of MX`."""
    args = [ca.MX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    return ca.Function(f"{fn.name()}_changed", args, change(list(fn(*args))))


def test_a_non_finite_model_is_named(tiny):
    """A discrete A with a NaN entry (forced into the prologue): non_finite_model, before
    anything else is looked at."""
    solver = tiny[Phase.LONG]

    def nan_a(outputs):
        outputs[0] = outputs[0] * np.nan
        return outputs

    forced = _with(solver, prologue=_wrapped(solver.problem.kernels.prologue, nan_a))
    inputs = example_inputs(solver, 3)[1]
    assert diagnose(forced, inputs, SolveStatus.RESIDUAL) is SolveStatus.NON_FINITE_MODEL
    assert diagnose(solver, inputs, SolveStatus.RESIDUAL) is SolveStatus.RESIDUAL  # sane data


def test_an_infeasible_qp_is_named_by_daqps_exit_flag(tiny):
    """A QP whose box says y0 <= -1 while its first general row (made y0) asks >= 1: DAQP
    exits -1, the step's status is infeasible; crossed bounds are never solved
    (non_finite_qp, the `skip` flag)."""
    solver = tiny[Phase.LONG]
    n_z = solver.problem.qp_parts.n_z

    def infeasible(outputs):
        m_t, f, lower, upper = outputs[:4]
        e0 = ca.DM.zeros(n_z, 1)
        e0[0] = 1
        m_t = ca.horzcat(e0, m_t[:, 1:])
        lower = ca.vertcat(lower[:n_z], 1, lower[n_z + 1 :])
        upper = ca.vertcat(-1, upper[1:n_z], 10, upper[n_z + 1 :])
        return [m_t, f, lower, upper, *outputs[4:]]

    def crossed(outputs):
        outputs[4] = ca.MX(1)  # what qp_data sets for crossed or absurd bounds
        return outputs

    inputs = example_inputs(solver, 3)[1]
    qp_data = solver.problem.qp_parts.qp_data
    bad = _with(solver, qp_data=_wrapped(qp_data, infeasible))
    assert diagnose(bad, inputs, SolveStatus.RESIDUAL) is SolveStatus.INFEASIBLE
    skipped = _with(solver, qp_data=_wrapped(qp_data, crossed))
    assert diagnose(skipped, inputs, SolveStatus.RESIDUAL) is SolveStatus.NON_FINITE_QP


def test_the_c_runtimes_flags_map_to_the_same_words():
    assert runtime_status(True, RuntimeStatus.CLAMPED, 0.0) is SolveStatus.SOLVED
    rejected = RuntimeStatus.REJECTED | RuntimeStatus.FALLBACK
    assert runtime_status(False, rejected, np.inf) is SolveStatus.INPUT_REFUSED
    assert runtime_status(False, RuntimeStatus.FALLBACK, 0.5) is SolveStatus.RESIDUAL
    assert runtime_status(False, RuntimeStatus.FALLBACK, np.inf) is SolveStatus.FALLBACK


def _command(ok: bool, status: str, dt: float = 0.25) -> Command:
    nothing = np.zeros(0)
    return Command(nothing, nothing, dt, Hold.ZOH, Phase.LONG, ok, 0.0, nothing, 0.0, nothing,
                   status=status)  # fmt: skip


def test_one_event_per_run_of_failures_and_counts_per_status():
    """ok, 3 infeasible, ok, 2 iteration_limit then 1 infeasible: three runs (a change of
    status starts a run), counts 4 and 2, the first at 0.25 s."""
    faults = SolverFaults()
    sequence = ["solved", *["infeasible"] * 3, "solved", "iteration_limit", "iteration_limit",
                "infeasible"]  # fmt: skip
    for k, status in enumerate(sequence):
        faults.record(0.25 * k, _command(status == "solved", status))
    events = faults.merged([{"t": 0.0, "kind": "stage_change"}, {"t": 1.0, "kind": "x"}])
    runs = [e for e in events if e["kind"] == "solver_failure"]
    assert [(e["t"], e["status"], e["steps"], e["duration_s"]) for e in runs] == [
        (0.25, "infeasible", 3, 0.75), (1.25, "iteration_limit", 2, 0.5),
        (1.75, "infeasible", 1, 0.25),
    ]  # fmt: skip
    assert [e["t"] for e in events] == sorted(e["t"] for e in events)
    assert [e["kind"] for e in events][:2] == ["stage_change", "solver_failure"]
    assert solver_failure_metrics(events) == {
        "solver_failure_statuses": {"infeasible": 4, "iteration_limit": 2},
        "first_solver_failure": {"t_s": 0.25, "status": "infeasible"},
    }
    assert solver_failure_metrics([]) == {
        "solver_failure_statuses": {}, "first_solver_failure": None,
    }  # fmt: skip
    assert SolverFaults().merged(events) is events  # no failures: the events as they were


@pytest.mark.slow
def test_a_controller_failed_run_says_why():
    """The refused fast-lag model (the unstable series) flown anyway on the short paper
    mission: every step fails as non_finite_qp from t = 0, the run ends `controller_failed`
    once the failures exceed the 2 s limit, and metrics.json and the events say status,
    first time and length."""
    scenario = short_paper_scenario()
    vehicle = dataclasses.replace(
        scenario.vehicle, thrusters=dataclasses.replace(scenario.vehicle.thrusters, lag=FAST_LAG)
    )
    controller = _controller(vehicle, scenario.mpc, Method.SERIES)
    result = run_mission(scenario, controller, ControllerKind.QLPV_MPC)
    assert result.failure_cause.value == "controller_failed"
    metrics = mission_metrics(scenario, result)
    steps = result.solver_failures
    assert steps >= 8  # more than 2 s of 0.25 s steps
    assert metrics["solver_failure_statuses"] == {"non_finite_qp": steps}
    assert metrics["first_solver_failure"] == {"t_s": 0.0, "status": "non_finite_qp"}
    runs = [e for e in result.events if e["kind"] == "solver_failure"]
    assert runs == [{"t": 0.0, "kind": "solver_failure", "status": "non_finite_qp",
                     "steps": steps, "duration_s": pytest.approx(0.25 * steps)}]  # fmt: skip
    failed = next(e for e in result.events if e["kind"] == "failed")
    assert failed["cause"] == "controller_failed" and failed["t"] > runs[0]["t"]


@pytest.mark.slow
def test_a_nominal_run_reports_no_failures():
    """The short paper mission docks with no failure: the new fields are empty, no
    solver_failure event."""
    scenario = short_paper_scenario()
    result = run_mission(scenario, build_controller(scenario, "qlpv_mpc"), "qlpv_mpc")
    assert result.success
    metrics = mission_metrics(scenario, result)
    assert metrics["solver_failures"] == 0
    assert metrics["solver_failure_statuses"] == {} and metrics["first_solver_failure"] is None
    assert all(e["kind"] != "solver_failure" for e in result.events)
