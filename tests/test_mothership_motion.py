"""Mother-ship motion: the safe expression compiler, exact rates, the paper's start pose."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from uuv_casadi.config import from_mapping
from uuv_casadi.errors import ConfigError
from uuv_casadi.model.mothership_motion import (
    DriftingMotion,
    MothershipMotionConfig,
    MothershipTrajectory,
    MotionExpression,
    PrescribedMotion,
    SinusoidalHeave,
)

ALLOWED = [
    ("5 + 0.0082*t + 0.000006*t**2", lambda t: 5 + 0.0082 * t + 0.000006 * t**2),
    ("12 - sin(0.008*t + 300)", lambda t: 12 - np.sin(0.008 * t + 300)),
    ("radians(0.23*t)", lambda t: np.deg2rad(0.23 * t)),
    ("-(t/7) + +2", lambda t: -(t / 7) + 2),
    ("cos(t)*tan(0.001*t) - exp(-t/50)", lambda t: np.cos(t) * np.tan(0.001 * t) - np.exp(-t / 50)),
    ("sqrt(1 + t) * abs(t - 3) + pi", lambda t: np.sqrt(1 + t) * np.abs(t - 3) + np.pi),
    ("4", lambda t: 4.0 + 0 * t),
]

FORBIDDEN = [
    ("__import__('os')", r"call of '__import__' is not allowed"),
    ("os.system('ls')", r"call of 'os\.system' is not allowed"),
    ("t.real", r"attribute access is not allowed"),
    ("().__class__", r"attribute access is not allowed"),
    ("foo * t", r"name 'foo' is not allowed"),
    ("e**t", r"name 'e' is not allowed"),
    ("log(t)", r"call of 'log' is not allowed"),
    ("sin(t, 2)", r"sin\(\) takes exactly one plain argument"),
    ("sin(x=t)", r"sin\(\) takes exactly one plain argument"),
    ("t % 2", r"operator .* is not allowed"),
    ("t // 2", r"operator .* is not allowed"),
    ("t < 2", r"Compare is not allowed"),
    ("[t][0]", r"Subscript is not allowed"),
    ("lambda: 1", r"Lambda is not allowed"),
    ("'a'", r"constant 'a' is not allowed"),
    ("True", r"constant True is not allowed"),
    ("1j * t", r"constant 1j is not allowed"),
    ("1 +", r"not a valid expression"),
    ("sin(t", r"not a valid expression"),
    ("t; import os", r"not a valid expression"),
    ("", r"not a valid expression"),
    ("(" * 300 + "t" + ")" * 300, r"not a valid expression|nested too deeply"),
    ("1/0", r"value of '1/0' is not finite at t = 0"),
    ("9**9**9", r"is not finite at t = 0"),
    ("sqrt(t)", r"time derivative of 'sqrt\(t\)' is not finite at t = 0"),
    ("t" * 2000, r"longer than"),
]


@pytest.mark.parametrize(("source", "reference"), ALLOWED)
def test_allowed_expressions_evaluate_vectorised(source, reference):
    f = MotionExpression(source)
    t = np.linspace(0.0, 1200.0, 37)
    np.testing.assert_allclose(f(t), reference(t), rtol=1e-14, atol=1e-14)
    assert f(np.array([[1.0, 2.0]])).shape == (1, 2)
    assert f(3.0) == pytest.approx(reference(3.0), rel=1e-14)


@pytest.mark.parametrize(("source", "message"), FORBIDDEN)
def test_forbidden_expressions_raise_one_line_value_error(source, message):
    with pytest.raises(ValueError, match=message) as info:
        MotionExpression(source)
    assert "\n" not in str(info.value)


def test_out_of_domain_evaluation_raises():
    f = MotionExpression("sqrt(10 - t)")
    with pytest.raises(ValueError, match=r"not finite at t = 11 s"):
        f(np.array([0.0, 11.0]))


@pytest.mark.parametrize(("source", "_"), ALLOWED)
def test_derivative_matches_central_differences(source, _):
    f = MotionExpression(source)
    t = np.linspace(1.0, 1200.0, 41) + 0.123  # off the kink of abs(t - 3)
    h = 1e-4
    numeric = (f(t + h) - f(t - h)) / (2 * h)
    np.testing.assert_allclose(f.derivative(t), numeric, rtol=1e-6, atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 1500.0))
def test_paper_depth_law_rate_is_exact(t):
    rate = MotionExpression("12 - sin(0.008*t + 300)").derivative(t)
    assert rate == pytest.approx(-0.008 * math.cos(0.008 * t + 300), abs=1e-15)


def test_paper_defaults_reproduce_the_start_pose():
    trajectory = MothershipMotionConfig(prescribed=PrescribedMotion()).build(np.zeros(3))
    assert isinstance(trajectory, MothershipTrajectory)
    pose = trajectory.pose(0.0)
    np.testing.assert_allclose(pose, [5.0, 5.0, 12.0 - math.sin(300.0), 0, 0, 0], atol=1e-14)
    assert pose[2] == pytest.approx(13.0, abs=3e-4)  # docs/paper.md §8: 13 m depth
    np.testing.assert_allclose(
        trajectory.velocity(0.0), [0.0082, 0.0082, -0.008 * math.cos(300), 0, 0, math.radians(0.23)]
    )
    times = np.array([0.0, 100.0, 1200.0])
    poses = trajectory.poses(times)
    assert poses.shape == (3, 6)
    np.testing.assert_allclose(poses[2, 5], math.radians(0.23 * 1200.0))
    np.testing.assert_allclose(poses[1], trajectory.pose(100.0))
    np.testing.assert_allclose(trajectory.velocities(times)[1], trajectory.velocity(100.0))


def test_drifting_velocity_is_current_plus_heave_rate():
    motion = DriftingMotion(
        start_m=(1.0, -2.0), mean_depth_m=20.0, amplitude_m=0.8, period_s=60.0, phase_rad=0.3,
        heading_deg=30.0,
    )  # fmt: skip
    current = np.array([0.2, -0.15, 0.0])
    trajectory = MothershipMotionConfig(kind="drifting", drifting=motion).build(current)
    t = 17.0
    omega = 2 * math.pi / 60.0
    expected_rate = [0.2, -0.15, 0.8 * omega * math.cos(omega * t + 0.3), 0, 0, 0]
    np.testing.assert_allclose(trajectory.velocity(t), expected_rate, atol=1e-15)
    expected_pose = [1 + 0.2 * t, -2 - 0.15 * t, 20 + 0.8 * math.sin(omega * t + 0.3), 0, 0]
    np.testing.assert_allclose(trajectory.pose(t), [*expected_pose, math.radians(30.0)])
    h = 1e-5
    numeric = (trajectory.pose(t + h) - trajectory.pose(t - h)) / (2 * h)
    np.testing.assert_allclose(trajectory.velocity(t), numeric, atol=1e-9)


@pytest.mark.parametrize("turn_rate_deg_s", [0.0, 0.4, -1.5])
def test_turning_ship_pose_is_the_integral_of_its_velocity(turn_rate_deg_s):
    """The closed-form track of a ship making 0.3 m/s through a current on a steady turn,
    against scipy's integration of current + speed [cos psi, sin psi] over 600 s; the
    heading turns at the set rate."""
    motion = DriftingMotion(
        start_m=(4.0, -3.0), heading_deg=50.0, speed_m_s=0.3, turn_rate_deg_s=turn_rate_deg_s
    )
    current = np.array([0.1, 0.25, 0.0])
    trajectory = motion.trajectory(current)
    r, psi0 = math.radians(turn_rate_deg_s), math.radians(50.0)

    def rate(t, xy):
        psi = psi0 + r * t
        return [0.1 + 0.3 * math.cos(psi), 0.25 + 0.3 * math.sin(psi)]

    times = np.linspace(0.0, 600.0, 13)
    track = solve_ivp(rate, (0.0, 600.0), [4.0, -3.0], t_eval=times, rtol=1e-11, atol=1e-11)
    poses = trajectory.poses(times)
    np.testing.assert_allclose(poses[:, :2], track.y.T, atol=1e-7)
    np.testing.assert_allclose(poses[:, 5], psi0 + r * times, atol=1e-12)
    rates = trajectory.velocities(times)
    np.testing.assert_allclose(rates[:, :2], [rate(t, None) for t in times], atol=1e-12)
    np.testing.assert_allclose(rates[:, 5], r)


def test_drifting_defaults_copy_the_paper_depth_law():
    trajectory = DriftingMotion().trajectory(np.zeros(3))
    paper = MotionExpression("12 - sin(0.008*t + 300)")
    times = np.linspace(0.0, 1200.0, 25)
    np.testing.assert_allclose(trajectory.poses(times)[:, 2], paper(times), atol=1e-12)
    np.testing.assert_allclose(trajectory.velocities(times)[:, 2], paper.derivative(times))


def test_sinusoidal_heave_is_the_paper_depth_law_in_numbers():
    """12 - sin(0.008 t + 300) as (mean 12, amplitude 1, period 2 pi / 0.008, phase 300); the
    rate against central differences of the value."""
    heave = SinusoidalHeave(12.0, 1.0, 2 * math.pi / 0.008, 300.0)
    paper = MotionExpression("12 - sin(0.008*t + 300)")
    times = np.linspace(0.0, 1200.0, 49)
    np.testing.assert_allclose(heave(times), paper(times), atol=1e-12)
    h = 1e-3
    central = (heave(times + h) - heave(times - h)) / (2 * h)
    np.testing.assert_allclose(heave.derivative(times), central, atol=1e-9)
    data = {"kind": "prescribed", "prescribed": {"z": {"mean_depth_m": 12.0, "amplitude_m": 1.0,
            "period_s": 2 * math.pi / 0.008, "phase_rad": 300.0}}}  # fmt: skip
    config = from_mapping(MothershipMotionConfig, data, "scenario.yaml", "motion")
    np.testing.assert_allclose(config.build(np.zeros(3)).poses(times)[:, 2], paper(times))
    bad = {"kind": "prescribed", "prescribed": {"z": {"mean_depth_m": 12.0}}}
    with pytest.raises(ConfigError, match=r"motion\.prescribed\.z"):
        from_mapping(MothershipMotionConfig, bad, "scenario.yaml", "motion")


def test_config_from_yaml_mapping_names_the_key():
    data = {"kind": "prescribed", "prescribed": {"x": "2*t", "psi": "radians(10)"}}
    config = from_mapping(MothershipMotionConfig, data, "scenario.yaml", "mothership_motion")
    assert config.build(np.zeros(3)).pose(3.0)[0] == pytest.approx(6.0)
    bad = {"kind": "prescribed", "prescribed": {"z": "__import__('os').system('ls')"}}
    with pytest.raises(ConfigError, match=r"^scenario\.yaml: motion\.prescribed\.z: .*not allowed"):
        from_mapping(MothershipMotionConfig, bad, "scenario.yaml", "motion")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"kind": "drifting"}, r"motion\.drifting: missing for kind 'drifting'"),
        ({"kind": "prescribed"}, r"motion\.prescribed: missing for kind 'prescribed'"),
        ({"prescribed": {}, "drifting": {}}, r"motion\.drifting: not used with kind 'prescribed'"),
        ({"kind": "towed", "prescribed": {}}, r"motion\.kind: expected one of"),
        ({"kind": "drifting", "drifting": {"period_s": 0}}, r"drifting\.period_s: expected a pos"),
        ({"kind": "drifting", "drifting": {"amplitude_m": 30.0}}, r"drifting\.amplitude_m"),
        ({"kind": "drifting", "drifting": {"start_m": [1.0]}}, r"drifting\.start_m: expected a li"),
        ({"kind": "drifting", "drifting": {"speed_m_s": -0.1}}, r"drifting\.speed_m_s: expected"),
        ({"kind": "drifting", "drifting": {"turn_rate_deg_s": 20}}, r"drifting\.turn_rate_deg_s"),
    ],
)
def test_bad_motion_config_names_the_key(data, message):
    with pytest.raises(ConfigError, match=message):
        from_mapping(MothershipMotionConfig, data, "s.yaml", "motion")


def test_bad_current_is_rejected():
    with pytest.raises(ValueError, match=r"finite NED current"):
        DriftingMotion().trajectory(np.array([np.nan, 0.0, 0.0]))


def test_configs_pickle_for_worker_processes():
    config = MothershipMotionConfig(prescribed=PrescribedMotion(x="2*t + sin(t)"))
    clone = pickle.loads(pickle.dumps(config))
    assert clone == config
    times = np.array([0.0, 3.0])
    np.testing.assert_allclose(
        clone.build(np.zeros(3)).poses(times), config.build(np.zeros(3)).poses(times)
    )
