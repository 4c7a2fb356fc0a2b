"""The MPC's weights: Bryson's rule against its definition, the raw form's exact numbers,
layering a rule over another, and per-input move weights in the QP."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.qp import Formulation
from uuv_casadi.formulation.signature import StepInputs, call_step
from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.formulation.weights import (
    AcceptableError,
    BrysonWeights,
    RawWeights,
    WeightRule,
    Weights,
)
from uuv_casadi.model.derived import max_generalised_force
from uuv_casadi.model.thrusters import control_layout, thrust_allocation
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.layers import scenario_mapping

from .conftest import PAPER, ROOT, TINY_PHASE

HEAVY = ROOT / "models" / "bluerov2_heavy.yaml"
ROV_SCENARIO = ROOT / "configs" / "bluerov2_docking.yaml"


def _authority_by_lp(vehicle) -> list[float]:
    """Each input's authority from its definition, by linear programming: the largest s
    with lower <= P (s e_j) <= upper and lower <= P (-s e_j) <= upper."""
    pinv, thr = thrust_allocation(vehicle), vehicle.thrusters
    reach = []
    for j in range(pinv.shape[1]):
        col = pinv[:, j]
        a_ub = np.concatenate([col, -col, -col, col])[:, None]
        b_ub = np.concatenate([thr.upper_N, -thr.lower_N, thr.upper_N, -thr.lower_N])
        res = linprog(c=[-1.0], A_ub=a_ub, b_ub=b_ub, bounds=[(0, None)])
        assert res.status == 0
        reach.append(res.x[0])
    return reach


def test_bryson_weights_follow_their_definition():
    """Q_ii = 1 / e_i^2 [m, rad], R_jj = 1 / (f F_j)^2 with F_j the LP authority."""
    vehicle = load_vehicle(HEAVY)
    names = control_layout(vehicle).outputs.names
    authority = _authority_by_lp(vehicle)
    np.testing.assert_allclose(list(max_generalised_force(vehicle).values()), authority, rtol=1e-9)
    error = AcceptableError(x_m=0.5, y_m=0.25, z_m=0.1, phi_deg=3, theta_deg=6, psi_deg=9)
    weights = Weights(WeightRule.BRYSON, BrysonWeights(error, 0.05)).resolve(names, authority)
    expected_q = [1 / 0.5**2, 1 / 0.25**2, 1 / 0.1**2] + [
        1 / math.radians(a) ** 2 for a in (3, 6, 9)
    ]
    np.testing.assert_allclose(weights.outputs, expected_q, rtol=1e-12)
    np.testing.assert_allclose(weights.moves, [1 / (0.05 * f) ** 2 for f in authority], rtol=1e-9)
    np.testing.assert_allclose(weights.acceptable_moves(), 0.05 * np.array(authority), rtol=1e-9)


def test_left_out_attitude_errors_are_the_phase_limits():
    """Roll and pitch left out: Bryson's acceptable error of a commanded one is the phase's
    own limit on it (the BlueROV2 scenario's 5 deg: 1 / 0.0873^2 = 131 1/rad^2), else (no
    limit, or a passive angle the controller only predicts) 18 deg."""
    scenario = load_scenario(ROV_SCENARIO)
    control = control_layout(scenario.vehicle)
    names = control.outputs.names
    authority = list(max_generalised_force(scenario.vehicle).values())
    spec = scenario.mpc.phases[Phase.LONG]
    assert spec.constraints.roll_max_deg == spec.constraints.pitch_max_deg == 5
    q = dict(zip(names, spec.resolved_weights(control, authority).outputs, strict=True))
    assert q["phi"] == q["theta"] == pytest.approx(1 / math.radians(5) ** 2, rel=1e-12)
    assert q["psi"] == pytest.approx(1 / math.radians(8) ** 2, rel=1e-12)
    free = dataclasses.replace(spec.constraints, roll_max_deg=None, pitch_max_deg=None)
    q = dataclasses.replace(spec, constraints=free).resolved_weights(control, authority).outputs
    assert q[3] == q[4] == pytest.approx(1 / math.radians(18) ** 2, rel=1e-12)
    stated = Weights(bryson=BrysonWeights(AcceptableError(phi_deg=2.0)))
    q = dataclasses.replace(spec, weights=stated).resolved_weights(control, authority).outputs
    assert q[3] == pytest.approx(1 / math.radians(2) ** 2, rel=1e-12)  # the file's wins
    six = load_scenario(ROOT / "configs" / "bluerov2_six_thrusters.yaml")  # pitch passive
    six_control = control_layout(six.vehicle)
    six_authority = list(max_generalised_force(six.vehicle).values())
    q = dict(
        zip(
            six_control.outputs.names,
            six.mpc.phases[Phase.LONG].resolved_weights(six_control, six_authority).outputs,
            strict=True,
        )
    )
    assert q["phi"] == pytest.approx(1 / math.radians(5) ** 2, rel=1e-12)  # commanded
    assert q["theta"] == pytest.approx(1 / math.radians(18) ** 2, rel=1e-12)  # predicted only


@settings(max_examples=30, deadline=None)
@given(scale=st.floats(0.01, 100.0), fraction=st.floats(1e-3, 1.0))
def test_bryson_move_weights_scale_with_the_thrusters(scale, fraction):
    """Thrusters k times stronger: every move weight k^2 times smaller (a cost in the
    vehicle's own units), the output weights unchanged."""
    names, authority = ("x", "y", "psi"), (120.0, 80.0, 30.0)
    rule = Weights(bryson=BrysonWeights(acceptable_move_fraction=fraction))
    base = rule.resolve(names, authority)
    scaled = rule.resolve(names, [scale * a for a in authority])
    np.testing.assert_allclose(np.array(base.moves) / scale**2, scaled.moves, rtol=1e-12)
    assert base.outputs == scaled.outputs


def test_raw_weights_are_the_paper_numbers_exactly():
    scenario = load_scenario(PAPER)
    names = scenario.vehicle and control_layout(scenario.vehicle).outputs.names
    authority = list(max_generalised_force(scenario.vehicle).values())
    for spec in scenario.mpc.phases.values():
        assert spec.weights.kind is WeightRule.RAW
        resolved = spec.weights.resolve(names, authority)
        assert resolved.outputs == (1.0, 1.0, 1.0, 10.0, 50.0)
        assert resolved.moves == (0.0007,) * 5


def test_a_rule_of_another_kind_replaces_the_base_block(tmp_path):
    """The BlueROV2 scenario states `kind: bryson` over the paper's raw block: nothing of the
    raw block survives the layering, and the weights resolve to this vehicle's."""
    phases = scenario_mapping(ROV_SCENARIO)["mpc"]["phases"]
    assert phases["long"]["weights"] == {"kind": "bryson"}
    child = tmp_path / "child.yaml"
    child.write_text(
        f"base: {ROV_SCENARIO}\nmpc:\n  phases:\n    long:\n      weights:\n"
        "        bryson: {acceptable_move_fraction: 0.1}\n"
    )
    merged = scenario_mapping(child)["mpc"]["phases"]["long"]["weights"]
    assert merged == {"kind": "bryson", "bryson": {"acceptable_move_fraction": 0.1}}


def _paper_with(tmp_path, weights: dict) -> str:
    data = yaml.safe_load(PAPER.read_text())
    data["vehicle"], data["mothership"] = (
        str(PAPER.parent / data["vehicle"]),
        str(PAPER.parent / data["mothership"]),
    )
    data["mpc"]["phases"]["long"]["weights"] = weights
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.mark.parametrize(
    ("weights", "message"),
    [
        ({"kind": "raw", "raw": {"outputs": [1, 1, 1, 10], "move": 1e-3}},
         r"weights\.raw\.outputs: expected 5 weights \(x, y, z, theta, psi\)"),
        ({"kind": "raw", "raw": {"outputs": [1, 1, 1, 10, 50], "move": [1e-3, 1e-3]}},
         r"weights\.raw\.move: expected 1 or 5 weights, got 2"),
        ({"kind": "raw"}, r"weights\.raw: missing for kind 'raw'"),
        ({"kind": "bryson", "raw": {"outputs": [1], "move": 1.0}},
         r"weights\.raw: not used with kind 'bryson'"),
        ({"kind": "bryson", "bryson": {"acceptable_moves": 0.1}},
         r"weights\.bryson\.acceptable_moves"),
        ({"bryson": {"acceptable_error": {"x_m": -1}}}, r"acceptable_error\.x_m: expected"),
        ({"kind": "lqr"}, r"weights\.kind: expected one of 'bryson', 'raw'"),
    ],
)  # fmt: skip
def test_bad_weights_are_one_line_errors_naming_the_key(tmp_path, weights, message):
    path = _paper_with(tmp_path, weights)
    with pytest.raises(ConfigError, match=message) as info:
        load_scenario(path)
    assert str(info.value).startswith(path) and "\n" not in str(info.value)


def test_per_input_move_weights_reach_the_condensed_qp():
    """The BlueROV2's Bryson weights differ per input (N vs N m): the condensed QP (DAQP)
    and IPOPT on the uncondensed recursion still have the same minimiser, and it differs
    from the one with every move weighted alike."""
    scenario = load_scenario(ROV_SCENARIO)
    phases = {p: dataclasses.replace(s, **TINY_PHASE) for p, s in scenario.mpc.phases.items()}
    mpc = dataclasses.replace(scenario.mpc, phases={Phase.SHORT: phases[Phase.SHORT]})
    qp = build_phase_solvers(scenario.vehicle, mpc)[Phase.SHORT]
    ipopt = build_phase_solvers(scenario.vehicle, mpc, Formulation.IPOPT_REFERENCE)[Phase.SHORT]
    moves = qp.problem.weights.moves
    assert max(moves) / min(moves) > 10  # the moments' authority is much smaller
    n, m, p = qp.problem.n_states, qp.problem.control.n_inputs, qp.problem.control.n_outputs
    ref = np.zeros((p, TINY_PHASE["horizon"]))
    ref[:3] = np.array([[0.3], [-0.2], [0.1]])
    ref[-1] = 0.2  # heading [rad]
    step = StepInputs(
        x=np.zeros(n), x_prev=np.zeros(n), u_start=np.zeros(m), u_end=np.zeros(m), ref=ref,
        depth_limit=np.full((1, TINY_PHASE["horizon"]), 10.0), psi_ms=0.0,
        du_guess=np.zeros((m, TINY_PHASE["moves"])), d_prev=np.zeros(n), d_gain=1.0,
        current=np.zeros(3),
    )  # fmt: skip
    out_qp, out_ip = call_step(qp.function, step), call_step(ipopt.function, step)
    scale = max(np.abs(out_ip.du).max(), 1.0)
    np.testing.assert_allclose(out_qp.du, out_ip.du, rtol=0, atol=1e-6 * scale)
    same = dataclasses.replace(
        phases[Phase.SHORT],
        weights=Weights(WeightRule.RAW, raw=RawWeights(qp.problem.weights.outputs, min(moves))),
    )
    alike = build_phase_solvers(
        scenario.vehicle, dataclasses.replace(mpc, phases={Phase.SHORT: same})
    )[Phase.SHORT]
    assert np.abs(call_step(alike.function, step).du - out_qp.du).max() > 1e-3 * scale


def test_raw_weights_that_do_not_fit_the_vehicle_point_to_the_rule(tmp_path):
    """A file (no base) that flies the six-output BlueROV2 Heavy with the paper's five raw
    output weights is refused at its own key, and the one line says what follows the
    vehicle instead."""
    data = yaml.safe_load(PAPER.read_text())
    data["vehicle"] = str(PAPER.parents[1] / "models" / "bluerov2_heavy.yaml")
    data["mothership"] = str(PAPER.parent / data["mothership"])
    path = tmp_path / "heavy_raw.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert str(info.value) == (
        f"{path}: mpc.phases.long.weights.raw.outputs: expected 6 weights (x, y, z, phi, "
        "theta, psi) for this vehicle, got 5; or weights: {kind: bryson}, which follow the "
        "vehicle"
    )
