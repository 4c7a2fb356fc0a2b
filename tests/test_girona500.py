"""The Girona 500 example vehicle (models/girona500.yaml) is UWSim's published model, and it
docks on its scenario (configs/girona500_docking.yaml) with nothing set by hand.

The truth is UWSim's own equations and numbers, typed here from
uji-ros-pkg/underwater_simulation (commit f92bc8505392314375c338147b0b495abbb86d93):
underwater_vehicle_dynamics/config/dynamics_g500.yaml (Mrb, Ma, damping, quadratic
damping, the allocation matrix as a function of the commands du, ctf, dv, dh, the sphere
radius, mass, g, density, gravity_center, actuators_tau) and src/dynamics.py
(inverseDynamic: v_dot = (Mrb + Ma)^-1 (B(du) du - (C(v) - D(v)) v - g(eta)), with its
coriolisMatrix, dumpingMatrix and gravity). The toolkit's 6-DOF right-hand side, thrust
map and lag, built from the vehicle file, must give the same accelerations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.discretisation.hold import Method
from uuv_casadi.formulation.solvers import Execution
from uuv_casadi.model.dynamics import vehicle_rhs
from uuv_casadi.model.thrusters import (
    allocation_matrix,
    control_layout,
    lag_state_space,
    rpm_to_thrust,
)
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.reporting import mission_metrics
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import ROOT

VEHICLE = ROOT / "models" / "girona500.yaml"
SCENARIO = ROOT / "configs" / "girona500_docking.yaml"

# dynamics_g500.yaml, as published
MASS, G, RADIUS, DENSITY, ZG = 98.0, 9.81, 0.286, 1000.0, 0.05
CT, DV, DH, GAIN, TAU = 0.00006835, 0.35, 0.4, 1500.0, 0.2
DAMPING = np.array([0.0, 0.0, 0.0, -130.0, -130.0, -130.0])
QUADRATIC = np.array([-148.0, -148.0, -148.0, -180.0, -180.0, -180.0])
MRB = np.array([
    [98.0, 0.0, 0.0, 0.0, 4.9, -0.0],
    [0.0, 98.0, 0.0, -4.9, 0.0, 0.0],
    [0.0, 0.0, 98.0, 0.0, -0.0, 0.0],
    [0.0, -4.9, 0.0, 8.0, 0.0, 0.0],
    [4.9, 0.0, -0.0, 0.0, 8.0, 0.0],
    [-0.0, 0.0, 0.0, 0.0, 0.0, 8.0],
])  # fmt: skip
MA = np.diag([49.0, 49.0, 49.0, 0.0, 0.0, 0.0])


def _skew(x):
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def uwsim_acceleration(v: np.ndarray, p: np.ndarray, du: np.ndarray) -> np.ndarray:
    """v_dot of dynamics.py's inverseDynamic for body velocity v, pose p = [x, y, z, roll,
    pitch, yaw] (below the surface) and lagged commands du (scaled by actuators_gain)."""
    m = MRB + MA
    a = np.abs(du) * CT  # ct[i] * abs(du[i]); ctf = ctb
    b = np.array([
        [-a[0], -a[1], 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, a[4]],
        [0.0, 0.0, -a[2], -a[3], 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, -a[2] * DV, a[3] * DV, 0.0],
        [-a[0] * DH, a[1] * DH, 0.0, 0.0, 0.0],
    ])  # fmt: skip
    t = b @ du
    s1 = _skew(m[0:3, 0:3] @ v[0:3] + m[0:3, 3:6] @ v[3:6])
    s2 = _skew(m[3:6, 0:3] @ v[0:3] + m[3:6, 3:6] @ v[3:6])
    c = np.zeros((6, 6))
    c[0:3, 3:6], c[3:6, 0:3], c[3:6, 3:6] = -s1, -s1, -s2
    d = np.diag(DAMPING + QUADRATIC * np.abs(v))
    w = MASS * G
    f = 4 * math.pi * RADIUS**3 / 3 * DENSITY * G
    roll, pitch = p[3], p[4]
    g = np.array([
        (w - f) * math.sin(pitch),
        -(w - f) * math.cos(pitch) * math.sin(roll),
        -(w - f) * math.cos(pitch) * math.cos(roll),
        ZG * w * math.cos(pitch) * math.sin(roll),
        ZG * w * math.sin(pitch),
        0.0,
    ])  # fmt: skip
    return np.linalg.solve(m, t - (c - d) @ v - g)


def test_the_vehicle_file_flies_uwsims_equations():
    """At random states and commands, the toolkit's accelerations equal UWSim's to 1e-9 of
    their scale (every number of the file enters: mass, inertia about the CG, CG, buoyancy,
    added mass, damping, thrust map, thruster layout)."""
    vehicle = load_vehicle(VEHICLE)
    b = allocation_matrix(vehicle.thrusters)
    rng = np.random.default_rng(34)
    for _ in range(20):
        v = rng.uniform(-1, 1, 6) * [1.0, 0.8, 0.8, 0.5, 0.5, 0.5]
        p = np.concatenate([rng.uniform(-5, 5, 2), [rng.uniform(1, 20)], rng.uniform(-0.6, 0.6, 3)])
        du = rng.uniform(-GAIN, GAIN, 5)  # the commands at their full +-1 scale
        thrust = np.asarray(rpm_to_thrust(vehicle.thrusters, du)).ravel()
        ours = np.asarray(vehicle_rhs(vehicle, np.concatenate([v, p]), b @ thrust)).ravel()[:6]
        truth = uwsim_acceleration(v, p, du)
        assert np.abs(ours - truth).max() <= 1e-9 * max(1.0, np.abs(truth).max()), (ours, truth)


def test_the_thrust_limit_and_lag_are_uwsims():
    """Full command (du = +-1500) gives ct 1500^2 = 153.79 N either way, and the rpm lag is
    dynamics.py's first order du' = (u - du) / 0.2 (its backward Euler's continuous form)."""
    thrusters = load_vehicle(VEHICLE).thrusters
    full = np.asarray(rpm_to_thrust(thrusters, np.array([GAIN, -GAIN, GAIN, -GAIN, GAIN]))).ravel()
    assert full == pytest.approx(CT * GAIN**2 * np.array([1, -1, 1, -1, 1]), rel=1e-12)
    assert thrusters.upper_N == pytest.approx([CT * GAIN**2] * 5, rel=1e-12)
    assert thrusters.lower_N == pytest.approx([-CT * GAIN**2] * 5, rel=1e-12)
    a, bl, c = lag_state_space(thrusters.units[0].lag or thrusters.lag)
    assert a[0, 0] == pytest.approx(-1 / TAU) and bl[0, 0] == pytest.approx(1 / TAU)
    assert c.tolist() == [[1.0, 0.0]]


def test_the_scenario_takes_everything_from_the_vehicle_but_the_discretisation():
    """Bryson weights from the vehicle (the paper's raw weights replaced, said in a warning),
    `exact` in both phases, roll passive (5 commanded DOFs)."""
    scenario = load_scenario(SCENARIO)
    assert scenario.vehicle.name == "girona500"
    for spec in scenario.mpc.phases.values():
        assert spec.discretisation is Method.EXACT
        assert spec.weights.kind.value == "bryson"
    assert any("raw weights written for" in w for w in scenario.warnings)
    assert control_layout(scenario.vehicle).controlled == (0, 1, 2, 4, 5)  # all but roll


@pytest.mark.slow
def test_it_docks_on_seed_0():
    """Docked (rod in the fork) within a few cm, level, with no solver failure and no
    constraint violation (seeds 0-4 with the command: docs/vehicles.md). The CasADi
    backend: the same controller without the C build (35-65 s on the shared VM, by its load)."""
    scenario = load_scenario(SCENARIO)
    kind = ControllerKind.QLPV_MPC
    controller = build_controller(scenario, kind, Execution.CASADI)
    try:
        result = run_mission(scenario, controller, kind)
    finally:
        controller.close()
    metrics = mission_metrics(scenario, result)
    assert result.success, (result.failure_cause, result.events[-3:])
    assert result.solver_failures == 0 and metrics["max_constraint_violation"] < 1e-6
    error = metrics["terminal_error"]
    assert abs(error["x_m"]) < 0.05 and abs(error["y_m"]) < 0.05, error
    assert metrics["attitude"]["roll"]["max_deg"] < 2.0, metrics["attitude"]


def test_the_budget_counts_a_mapped_kernel_per_call_and_its_code_once():
    """`check`'s estimate on an exact-discretisation vehicle: the split exponential maps a
    kernel over the lag chains (a CasADi Map, which has no instruction list); a call costs
    n times the mapped kernel's operations, its code (a loop) one body."""
    import casadi as ca

    from uuv_casadi.codegen.budget import operation_count

    x = ca.SX.sym("x", 2)
    body = ca.Function("body", [x], [x * x + 1])
    mapped = body.map(5)
    y = ca.MX.sym("y", 2, 5)
    caller = ca.Function("caller", [y], [2 * mapped(y)])
    n = body.n_instructions()
    assert operation_count(mapped) == 5 * n and operation_count(mapped, per_call=False) == n
    assert operation_count(caller) - operation_count(caller, per_call=False) == 4 * n
