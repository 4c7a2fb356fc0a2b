"""Vehicles beyond the paper's, flown closed loop: the BlueROV2 Heavy (every DOF commanded)
and the six-thruster BlueROV2 (roll commanded, pitch passive and predicted) dock on their
scenario, keep roll and pitch within their soft limits, and the C runtime in its own
process flies the Heavy as the in-process controller does."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.formulation.solvers import Execution
from uuv_casadi.metrics.docking import ATTITUDE_SETTLE_S
from uuv_casadi.reporting import mission_metrics
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import ROOT

pytestmark = pytest.mark.slow

HEAVY = ROOT / "configs" / "bluerov2_docking.yaml"
SIX = ROOT / "configs" / "bluerov2_six_thrusters.yaml"


def _fly(scenario, kind=ControllerKind.QLPV_MPC, execution=Execution.CASADI):
    controller = build_controller(scenario, kind, execution)
    try:
        result = run_mission(scenario, controller, kind)
    finally:
        controller.close()
    return result, mission_metrics(scenario, result), controller


@pytest.mark.parametrize("config", [HEAVY, SIX], ids=["heavy", "six_thrusters"])
def test_a_bluerov2_docks_level(config):
    """Docked within the station's 5 cm, no thrust beyond a limit, and |roll|, |pitch|
    <= 5 deg (the scenario's soft limits) after the first 10 s."""
    scenario = load_scenario(config)
    result, metrics, _ = _fly(scenario)
    assert result.success, (result.failure_cause, result.events[-3:])
    last = result.rows[-1]
    assert abs(last["rel_x_m"]) < 0.05 and abs(last["rel_y_m"]) < 0.05
    assert metrics["max_constraint_violation"] < 1e-6 and result.solver_failures == 0
    for axis in ("roll", "pitch"):
        assert metrics["attitude"][axis]["max_deg"] <= 5.0, metrics["attitude"]
        assert metrics["attitude"][axis]["time_above_limit_s"] == 0.0
    ts = result.timeseries()
    settled = ts["t"] >= ATTITUDE_SETTLE_S
    assert np.degrees(np.abs(ts["phi"][settled])).max() == pytest.approx(
        metrics["attitude"]["roll"]["max_deg"]
    )
    commanded = [c for c in result.log.columns if c.startswith("tau_")]
    expected = 6 if config == HEAVY else 5  # the six-thruster vehicle does not command pitch
    assert len(commanded) == expected and ("tau_q" in commanded) == (config == HEAVY)


def test_the_c_runtime_flies_the_heavy_as_the_in_process_controller():
    """The first 40 s (both phases' solvers loaded, the long phase flown): SIL = in-process
    to 1e-6 in every logged column but the timings, and the runtime's state size reported."""
    scenario = load_scenario(HEAVY)
    sim = dataclasses.replace(scenario.settings.simulation, duration_s=40.0)
    scenario = dataclasses.replace(
        scenario, settings=dataclasses.replace(scenario.settings, simulation=sim)
    )
    ours, _, _ = _fly(scenario)
    theirs, _, sil = _fly(scenario, ControllerKind.SIL)
    assert sil.runtime_bytes > 0
    a, b = ours.timeseries(), theirs.timeseries()
    assert len(a["t"]) == len(b["t"]) > 100
    for name, column in a.items():
        if name in ("solve_ms", "qp_iterations") or column.dtype.kind not in "fb":
            continue
        np.testing.assert_allclose(b[name], column, rtol=1e-6, atol=1e-6, err_msg=name)
    # The runtime warm-starts DAQP; the in-process step (CasADi's VM here) reports none.
    in_vm = scenario.settings.controllers.qlpv_backend is not Execution.C
    assert np.isnan(a["qp_iterations"]).all() == in_vm
    assert (b["qp_iterations"] >= 0).all() and np.median(b["qp_iterations"]) <= 5
