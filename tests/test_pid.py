"""PID baseline: the discrete law on hand-worked numbers, frames, wrap, and closed-loop signs;
gains derived from the vehicle against their pole placement and the discretised loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

from uuv_casadi.config import from_mapping
from uuv_casadi.controller.pid import (
    GainRule,
    PidConfig,
    PidController,
    PidGains,
    derived_gains,
    dof_plant,
    tracking_error,
)
from uuv_casadi.errors import ConfigError
from uuv_casadi.model.dynamics import mass_matrix
from uuv_casadi.model.layout import ETA, PAPER_CONTROL, ControlLayout
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario

from .conftest import ROOT

POSE = PAPER_CONTROL.outputs
#: The paper's gains (docs/paper.md §8) as configs/paper_docking.yaml states them.
PAPER_GAINS = PidConfig(
    x=PidGains(80.0, 0.001, 4000.0),
    y=PidGains(180.0, 0.001, 2000.0),
    z=PidGains(100.0, 0.001, 10000.0),
    theta=PidGains(1e5, 8.0, 8e5),
    psi=PidGains(1e5, 4.5, 8e5),
)
VEHICLES = ("han2025_uuv", "bluerov2_heavy", "bluerov2")

# m - X_udot, m - Y_vdot, m - Z_wdot, I_y - M_qdot, I_z - N_rdot of models/han2025_uuv.yaml
INERTIA = {"x": 1657.0, "y": 3140.0, "z": 3140.0, "theta": 3900.0, "psi": 4300.0}


def eta(x=0.0, y=0.0, z=0.0, theta=0.0, psi=0.0) -> np.ndarray:
    return np.array([x, y, z, 0.0, theta, psi])


@pytest.mark.parametrize("name", ["paper_docking.yaml", "montecarlo_table3.yaml"])
def test_the_paper_scenarios_state_the_paper_gains(name):
    pid = load_scenario(ROOT / "configs" / name).settings.controllers.pid
    axes = ("dt", "x", "y", "z", "theta", "psi")
    assert [getattr(pid, a) for a in axes] == [getattr(PAPER_GAINS, a) for a in axes]
    assert pid.x.continuous(0.1) == pytest.approx((80.0, 0.01, 400.0))
    assert PidConfig().x == "vehicle"  # the code's default: derived, not the paper's


def test_discrete_law_on_a_hand_worked_sequence():
    # errors e = ref - pose, at psi = 0 so body = earth axes:
    #   x: 1, 0.6, 0   y: 2, 2.5, 1   z: -1, -0.5, 0.5   theta: 0.1, 0.05, -0.02
    ref = np.array([1.0, 2.0, 3.0, 0.1, 0.0])
    poses = [eta(0.0, 0.0, 4.0, 0.0), eta(0.4, -0.5, 3.5, 0.05), eta(1.0, 1.0, 2.5, 0.12)]
    expected = [  # u = P e_k + I sum e + D (e_k - e_{k-1}), e_{-1} = e_0
        [80.001, 360.002, -100.001, 10000.8, 0.0],
        [48 + 0.0016 - 1600, 450 + 0.0045 + 1000, -50 - 0.0015 + 5000, 5000 + 1.2 - 40000, 0],
        [0.0016 - 2400, 180 + 0.0055 - 3000, 50 - 0.001 + 10000, -2000 + 1.04 - 56000, 0],
    ]
    controller = PidController(PAPER_GAINS, PAPER_CONTROL)
    for _ in range(2):  # and again after reset()
        for pose, tau in zip(poses, expected, strict=True):
            np.testing.assert_allclose(controller.step(pose, ref), tau, rtol=1e-12, atol=1e-9)
        controller.reset()


def test_heading_channel_on_a_hand_worked_sequence():
    ref = np.array([0.0, 0.0, 0.0, 0.0, 0.2])  # errors 0.2, 0.1, -0.05 rad
    controller = PidController(PAPER_GAINS, PAPER_CONTROL)
    taus = [controller.step(eta(psi=psi), ref)[4] for psi in (0.0, 0.1, 0.25)]
    assert taus == pytest.approx([20000.9, 10000 + 1.35 - 80000, -5000 + 1.125 - 120000])


def test_horizontal_error_is_rotated_into_the_body_frame_at_psi_90():
    pose = eta(psi=math.pi / 2)  # heading east: body x = east, body y = south
    north = tracking_error(pose, [1.0, 0.0, 0.0, 0.0, math.pi / 2], PAPER_CONTROL)
    east = tracking_error(pose, [0.0, 1.0, 0.0, 0.0, math.pi / 2], PAPER_CONTROL)
    np.testing.assert_allclose(north, [0.0, -1.0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(east, [1.0, 0.0, 0, 0, 0], atol=1e-15)
    tau = PidController(PAPER_GAINS, PAPER_CONTROL).step(pose, [1.0, 0.0, 0.0, 0.0, math.pi / 2])
    np.testing.assert_allclose(tau, [0.0, -180.001, 0, 0, 0], atol=1e-12)


def test_heading_error_and_its_difference_are_wrapped():
    deg = math.radians
    e = tracking_error(eta(psi=deg(179.0)), [0, 0, 0, 0, deg(-179.0)], PAPER_CONTROL)
    assert e[4] == pytest.approx(deg(2.0))
    controller = PidController(PAPER_GAINS, PAPER_CONTROL)
    ref = [0, 0, 0, 0, deg(179.0)]
    controller.step(eta(psi=0.0), ref)  # e_0 = 179 deg
    tau_r = controller.step(eta(psi=deg(-2.0)), ref)[4]  # e_1 = 181 deg -> -179 deg
    # sum e = 0; the step e_1 - e_0 is +2 deg through +-180, not -358 deg
    assert tau_r == pytest.approx(1e5 * deg(-179.0) + 8e5 * deg(2.0))


def test_integral_limit_and_force_clip():
    config = dataclasses.replace(PAPER_GAINS, x=PidGains(0.0, 0.001, 0.0), integral_limit=0.0025)
    controller = PidController(config, PAPER_CONTROL)
    taus = [controller.step(eta(), [1.0, 0, 0, 0, 0])[0] for _ in range(5)]
    assert taus == pytest.approx([0.001, 0.002, 0.0025, 0.0025, 0.0025])
    limits = (10.0, 20.0, 30.0, 40.0, 50.0)
    clipped = PidController(dataclasses.replace(PAPER_GAINS, max_force=limits), PAPER_CONTROL)
    tau = clipped.step(eta(), [100.0, -100.0, 100.0, -0.5, 0.5])
    np.testing.assert_allclose(tau, [10.0, -20.0, 30.0, -40.0, 50.0])


def simulate(axis: str, inertia: float, ref_value: float, steps: int) -> np.ndarray:
    """One axis as a pure inertia, J q'' = tau, exactly discretised (ZOH) at the PID period."""
    controller, dt = PidController(PAPER_GAINS, PAPER_CONTROL), PAPER_GAINS.dt
    ref = np.zeros(5)
    ref[POSE[axis]] = ref_value
    q, v, path = 0.0, 0.0, np.empty(steps)
    for k in range(steps):
        pose = np.zeros(6)
        pose[ETA[axis]] = q
        tau = controller.step(pose, ref)[POSE[axis]]  # tau is ordered like the pose targets
        q, v = q + v * dt + tau * dt**2 / (2 * inertia), v + tau * dt / inertia
        path[k] = q
    return path


@pytest.mark.parametrize(("axis", "ref_value"), [("x", 1.0), ("y", 1.0), ("z", 1.0)])
def test_translation_loops_converge_on_double_integrators(axis, ref_value):
    path = simulate(axis, INERTIA[axis], ref_value, steps=6000)  # 600 s
    assert abs(path[-1] - ref_value) < 5e-3 * ref_value  # the 0.001 integral bleeds off slowly
    assert np.all(np.abs(path[-100:] - ref_value) < 5e-3 * ref_value)


@pytest.mark.parametrize("axis", ["theta", "psi"])
def test_attitude_loops_converge_above_and_diverge_below_the_critical_inertia(axis):
    """D dt^2 / J too large makes the first-difference loop unstable (see PidConfig)."""
    settled = simulate(axis, 5000.0, 0.05, steps=3000)
    assert np.all(np.abs(settled[-100:] - 0.05) < 1e-3)
    unstable = simulate(axis, 4000.0, 0.05, steps=600)
    assert np.max(np.abs(unstable[-50:])) > 10 * 0.05


def test_planar_closed_loop_at_psi_90_reaches_the_reference():
    """Body forces rotated by the (held) heading drive an earth-frame point mass to the ref."""
    controller, dt, psi = PidController(PAPER_GAINS, PAPER_CONTROL), 0.1, math.pi / 2
    rot = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])
    inv_mass = np.diag([1 / INERTIA["x"], 1 / INERTIA["y"]])
    p, v, ref = np.zeros(2), np.zeros(2), np.array([3.0, -2.0, 0.0, 0.0, psi])
    for _ in range(6000):
        tau = controller.step(eta(p[0], p[1], psi=psi), ref)
        acc = rot @ inv_mass @ tau[:2]
        p, v = p + v * dt + 0.5 * acc * dt**2, v + acc * dt
    np.testing.assert_allclose(p, ref[:2], atol=0.02)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"x": {"p": -1.0, "i": 0.0, "d": 0.0}}, r"pid\.x\b"),  # a gain or `vehicle`
        ({"dt": 0.0}, r"pid\.dt: expected a positive period"),
        ({"integral_limit": -2.0}, r"pid\.integral_limit: expected a positive limit"),
    ],
)
def test_bad_pid_config_names_the_key(data, message):
    with pytest.raises(ConfigError, match=message):
        from_mapping(PidConfig, data, "c.yaml", "pid")


def test_bad_shapes_are_rejected():
    with pytest.raises(ValueError, match=r"expected pose \(6,\) and ref \(5,\)"):
        PidController(PAPER_GAINS, PAPER_CONTROL).step(np.zeros(5), np.zeros(5))


def test_max_force_and_gains_follow_the_commanded_dofs():
    full = ControlLayout.from_names(("surge", "sway", "heave", "roll", "pitch", "yaw"))
    with pytest.raises(ValueError, match=r"pid\.phi: 'vehicle' gains are resolved by for_vehicle"):
        PidController(PAPER_GAINS, full)
    with pytest.raises(ValueError, match=r"max_force: expected 5 limits"):
        PidController(dataclasses.replace(PAPER_GAINS, max_force=(1.0,) * 4), PAPER_CONTROL)
    roll = PidController(dataclasses.replace(PAPER_GAINS, phi=PidGains(2.0, 0.0, 0.0)), full)
    pose = np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0])  # rolled 0.1 rad to starboard
    tau = roll.step(pose, np.zeros(6))
    np.testing.assert_allclose(tau, [0, 0, 0, -0.2, 0, 0], atol=1e-15)  # tau_p = P e_phi


def test_max_force_can_be_the_vehicles_own():
    """`max_force: vehicle` is the largest force per commanded DOF through the allocation,
    the figures `model show` prints (here the BlueROV2 Heavy's six), not copied numbers."""
    from uuv_casadi.model.derived import max_generalised_force

    heavy = load_vehicle(ROOT / "models" / "bluerov2_heavy.yaml")
    config = from_mapping(PidConfig, {"max_force": "vehicle"}, "c.yaml", "pid")
    resolved = config.for_vehicle(heavy)
    assert resolved.max_force == tuple(max_generalised_force(heavy).values())
    stated = dataclasses.replace(PAPER_GAINS, phi=PidGains(1.0, 0.0, 0.0))
    assert len(resolved.max_force) == 6 and stated.for_vehicle(heavy) is stated
    tau = PidController(resolved, control_layout(heavy)).step(np.zeros(6), [1e3, 0, 0, 0, 0, 0])
    assert tau[0] == pytest.approx(resolved.max_force[0])  # clipped at the vehicle's limit
    with pytest.raises(ConfigError, match=r"pid\.max_force"):
        from_mapping(PidConfig, {"max_force": "ship"}, "c.yaml", "pid")


# -- gains derived from the vehicle ----------------------------------------------------------


def _vehicle(name: str):
    return load_vehicle(ROOT / "models" / f"{name}.yaml")


def test_bandwidth_is_the_lag_or_the_sampling_limit():
    """omega = min(omega_lag / 4, 0.05 / dt): the paper vehicle's lag a0 = 0.57 (rad/s)^2
    binds, the T200's a0 = 900 does not."""
    rule = GainRule()
    assert rule.bandwidth(_vehicle("han2025_uuv"), 0.1) == pytest.approx(math.sqrt(0.57) / 4)
    assert rule.bandwidth(_vehicle("bluerov2_heavy"), 0.1) == pytest.approx(0.5)
    assert rule.bandwidth(_vehicle("bluerov2_heavy"), 0.001) == pytest.approx(30.0 / 4)


def test_dof_plant_is_the_mass_damping_and_stiffness_diagonal():
    """The paper vehicle's surge m - X_udot = 1657 kg, -X_u = 400 N s/m; pitch stiffness
    h_L = z_g (W - B) + B GM_L (Fossen eq. 4.6), no stiffness in yaw."""
    paper = _vehicle("han2025_uuv")
    assert dof_plant(paper, 0) == pytest.approx((INERTIA["x"], 400.0, 0.0))
    m_q, _, k_q = dof_plant(paper, 4)
    assert m_q == pytest.approx(4900.0) and k_q == pytest.approx(paper.restoring_arms()[3])
    assert dof_plant(paper, 5)[2] == 0.0


@pytest.mark.parametrize("name", VEHICLES)
def test_derived_continuous_loop_has_its_poles_where_placed(name):
    """m s^3 + (d + Kd) s^2 + (k + Kp) s + Ki with the derived (Kp, Ki, Kd) has the roots
    omega (-zeta +- j sqrt(1 - zeta^2)) and -omega / n (numpy.roots), unless a gain was
    clamped at 0 by the vehicle's own damping or stiffness: then every root is stable."""
    vehicle, rule, dt = _vehicle(name), GainRule(), 0.1
    layout = control_layout(vehicle)
    omega, zeta = rule.bandwidth(vehicle, dt), rule.damping_ratio
    wanted = np.sort_complex(
        np.array(
            [
                omega * complex(-zeta, math.sqrt(1 - zeta**2)),
                omega * complex(-zeta, -math.sqrt(1 - zeta**2)),
                -omega / rule.integral_ratio,
            ]
        )
    )
    placed = 0
    for axis, gains in derived_gains(vehicle, layout, dt).items():
        dof = ("x", "y", "z", "phi", "theta", "psi").index(axis)
        m = mass_matrix(vehicle)[dof, dof]
        d, k = dof_plant(vehicle, dof)[1:]
        kp, ki, kd = gains.continuous(dt)
        roots = np.roots([m, d + kd, k + kp, ki])
        assert np.all(roots.real < 0), (name, axis)
        if kp > 0 and kd > 0:
            np.testing.assert_allclose(np.sort_complex(roots), wanted, rtol=1e-9, atol=1e-12)
            placed += 1
    assert placed >= 3  # most DOFs are placed, not clamped


def _discrete_loop(m, d, k, lag, gains: PidGains, dt: float) -> np.ndarray:
    """The closed loop's state-transition matrix: the plant m q'' + d q' + k q = T behind
    the thrusters' lag T'' + a1 T' + a0 T = a0 tau (unit DC gain; lag None: T = tau), held
    over each period (ZOH, exact by the matrix exponential), and the discrete law of the
    module docstring on e = -q; state [q, q', (T, T'), sum of e up to k-1, e_{k-1}]."""
    if lag is None:
        a, b = np.array([[0, 1], [-k / m, -d / m]]), np.array([0, 1 / m])
    else:
        a = np.array(
            [[0, 1, 0, 0], [-k / m, -d / m, 1 / m, 0], [0, 0, 0, 1], [0, 0, -lag.a0, -lag.a1]]
        )
        b = np.array([0, 0, 0, lag.a0])
    n = len(b)
    block = expm(np.block([[a, b[:, None]], [np.zeros((1, n + 1))]]) * dt)
    phi, gamma = block[:n, :n], block[:n, n]
    # u_k = P e_k + I (S_{k-1} + e_k) + D (e_k - e_{k-1}), e_k = -q_k
    u = np.zeros(n + 2)
    u[0], u[n], u[n + 1] = -(gains.p + gains.i + gains.d), gains.i, -gains.d
    loop = np.zeros((n + 2, n + 2))
    loop[:n, :n] = phi
    loop[:n, :] += np.outer(gamma, u)
    loop[n, n], loop[n, 0] = 1.0, -1.0  # S_k = S_{k-1} + e_k
    loop[n + 1, 0] = -1.0  # e_k
    return loop


def _radius(loop: np.ndarray) -> float:
    return float(max(abs(np.linalg.eigvals(loop))))


@pytest.mark.parametrize("name", VEHICLES)
@pytest.mark.parametrize("dt", [0.1, 0.05])
def test_derived_discrete_loop_with_the_lag_is_stable_on_every_commanded_dof(name, dt):
    vehicle = _vehicle(name)
    lag = vehicle.thrusters.lag
    for axis, gains in derived_gains(vehicle, control_layout(vehicle), dt).items():
        dof = ("x", "y", "z", "phi", "theta", "psi").index(axis)
        radius = _radius(_discrete_loop(*dof_plant(vehicle, dof), lag, gains, dt))
        assert radius < 1.0, (name, axis, radius)


def test_discrete_loop_model_reproduces_the_first_difference_caveat():
    """The loop model above is the law: on a pure inertia the paper's theta gains at
    dt = 0.1 s need J > ~4530 kg m^2 (PidConfig's caveat; simulated in
    test_attitude_loops_converge_above_and_diverge_below_the_critical_inertia)."""
    theta = PAPER_GAINS.theta
    assert _radius(_discrete_loop(4600.0, 0.0, 0.0, None, theta, 0.1)) < 1.0
    assert _radius(_discrete_loop(4450.0, 0.0, 0.0, None, theta, 0.1)) > 1.0


def test_a_stated_gain_overrides_the_derived_one():
    heavy = _vehicle("bluerov2_heavy")
    data = {"x": {"p": 1.0, "i": 2.0, "d": 3.0}, "y": "vehicle", "max_force": "vehicle"}
    resolved = from_mapping(PidConfig, data, "c.yaml", "pid").for_vehicle(heavy)
    derived = derived_gains(heavy, control_layout(heavy), 0.1)
    assert resolved.x == PidGains(1.0, 2.0, 3.0)
    assert [resolved.y, resolved.psi] == [derived["y"], derived["psi"]]


def test_a_vehicle_commanding_roll_gets_a_derived_roll_gain():
    """No phi stated and roll commanded (the BlueROV2 Heavy): a derived phi gain, and the
    loop pushes a starboard roll back (tau_p < 0; its P is 0, the restoring moment being
    stiffer than the placement asks)."""
    heavy = _vehicle("bluerov2_heavy")
    layout = control_layout(heavy)
    assert 3 in layout.controlled
    resolved = PidConfig().for_vehicle(heavy)
    assert resolved.phi == derived_gains(heavy, layout, 0.1)["phi"] and resolved.phi.d > 0
    tau = PidController(resolved, layout).step(np.array([0, 0, 0, 0.1, 0, 0]), np.zeros(6))
    assert tau[3] < 0
    paper = _vehicle("han2025_uuv")
    assert PidConfig().for_vehicle(paper).phi == "vehicle"  # not commanded: left alone


@pytest.mark.parametrize("name", ["bluerov2_docking.yaml", "bluerov2_six_thrusters.yaml"])
def test_the_bluerov2_scenarios_derive_their_gains(name):
    scenario = load_scenario(ROOT / "configs" / name)
    vehicle, pid = scenario.vehicle, scenario.settings.controllers.pid
    resolved = pid.for_vehicle(vehicle)
    for axis, gains in derived_gains(vehicle, control_layout(vehicle), pid.dt).items():
        assert getattr(pid, axis) == "vehicle" and getattr(resolved, axis) == gains


def test_unresolved_or_misspelt_vehicle_gains_are_rejected():
    with pytest.raises(ValueError, match=r"controllers\.pid\.x: 'vehicle' gains"):
        PidController(PidConfig(), PAPER_CONTROL)
    with pytest.raises(ConfigError, match=r"pid\.x: expected one of"):
        from_mapping(PidConfig, {"x": "vehicel"}, "c.yaml", "pid")
    with pytest.raises(ConfigError, match=r"pid\.x\.p: expected a gain >= 0"):
        from_mapping(PidGains, {"p": -1.0, "i": 0.0, "d": 0.0}, "c.yaml", "pid.x")
    with pytest.raises(ConfigError, match=r"damping_ratio"):
        from_mapping(GainRule, {"damping_ratio": 0.0}, "c.yaml", "rule")
