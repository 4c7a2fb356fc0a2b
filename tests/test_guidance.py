"""Guidance sensors and relative-pose estimator, checked against independently built truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import stats
from scipy.linalg import solve_discrete_are

from uuv_casadi.frames import rotation_matrix
from uuv_casadi.guidance import (
    EstimatorConfig,
    FixSource,
    MothershipTracker,
    NavConfig,
    NavigationSensor,
    OpticalConfig,
    OpticalSensor,
    PoseFilter,
    PositionFix,
    RelativeFix,
    UsblConfig,
    UsblSensor,
)

HALF = math.radians(40.0)
N_STATS = 4000


def eta(x: float, y: float, z: float, phi=0.0, theta=0.0, psi=0.0) -> np.ndarray:
    return np.array([x, y, z, phi, theta, psi], dtype=float)


def std_bounds(n: int, alpha: float = 1e-6) -> tuple[float, float]:
    """Two-sided bounds on s / sigma for n Gaussian samples: (n-1) s^2 / sigma^2 ~ chi2(n-1)."""
    lo = math.sqrt(stats.chi2.ppf(alpha / 2, n - 1) / (n - 1))
    hi = math.sqrt(stats.chi2.ppf(1 - alpha / 2, n - 1) / (n - 1))
    assert 0.9 < lo < hi < 1.1  # tighter than the 10 % asked for
    return lo, hi


def assert_std(samples: np.ndarray, sigma: float) -> None:
    lo, hi = std_bounds(len(samples))
    s = float(np.std(samples, ddof=1))
    assert lo * sigma <= s <= hi * sigma
    assert abs(float(np.mean(samples))) < 5.5 * sigma / math.sqrt(len(samples))


def test_rotation_matrix_axes() -> None:
    east = rotation_matrix(0.0, 0.0, math.pi / 2) @ [1.0, 0.0, 0.0]
    up = rotation_matrix(0.0, math.pi / 2, 0.0) @ [1.0, 0.0, 0.0]
    down = rotation_matrix(math.pi / 2, 0.0, 0.0) @ [0.0, 1.0, 0.0]
    np.testing.assert_allclose(east, [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(up, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(down, [0, 0, 1], atol=1e-12)
    r = rotation_matrix(0.3, -0.2, 2.5)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)


# ---------------------------------------------------------------- USBL


def test_usbl_rate_is_binomial_over_100_s() -> None:
    sensor = UsblSensor(UsblConfig(), np.random.default_rng(1))
    times = [k * 0.1 for k in range(1000)]
    fixes = [sensor.step(t, eta(0, 0, 5), eta(20, 10, 13)) for t in times]
    got = [f.t for f in fixes if f is not None]
    due, p = 100, 0.95
    assert abs(len(got) - due * p) <= 5 * math.sqrt(due * p * (1 - p))
    assert np.all(np.diff(got) > 1.0 - 1e-9)
    np.testing.assert_allclose(got, np.round(got), atol=1e-9)


@pytest.mark.parametrize(
    ("uuv_depth", "expect_fixes"), [(5.0, True), (12.4, True), (12.5, False), (14.0, False)]
)
def test_usbl_only_from_above_the_transponder(uuv_depth: float, expect_fixes: bool) -> None:
    sensor = UsblSensor(UsblConfig(dropout_prob=0.0), np.random.default_rng(2), (1.0, 0.0, -0.5))
    fixes = [sensor.step(t, eta(0, 0, uuv_depth), eta(10, 0, 13)) for t in range(10)]
    assert any(f is not None for f in fixes) is expect_fixes
    assert all(f is not None for f in fixes) is expect_fixes


def test_usbl_max_range() -> None:
    cfg = UsblConfig(dropout_prob=0.0)
    near = UsblSensor(cfg, np.random.default_rng(3))
    far = UsblSensor(cfg, np.random.default_rng(3))
    assert near.step(0.0, eta(0, 0, 5), eta(1990, 0, 13)) is not None
    assert far.step(0.0, eta(0, 0, 5), eta(2010, 0, 13)) is None


@pytest.mark.parametrize("processing", [0.0, 2.5])
def test_usbl_latency_delivers_the_past_geometry(processing: float) -> None:
    cfg = UsblConfig(
        noise_base_m=0.0, noise_per_m=0.0, dropout_prob=0.0, processing_latency_s=processing
    )
    sensor = UsblSensor(cfg, np.random.default_rng(4))

    def uuv(t: float) -> np.ndarray:
        return np.array([0.5 * t, 0.0, 10.0])

    def ms(t: float) -> np.ndarray:
        return np.array([1400.0, 5.0 * t - 100.0, 510.0])

    checked = 0
    for k in range(300):
        t = k * 0.1
        fix = sensor.step(t, eta(*uuv(t)), eta(*ms(t)))
        if fix is None or t < 3.0 + processing:  # the history must reach back the latency
            continue
        latency = np.linalg.norm(ms(t) - uuv(t)) / 1500.0
        assert 0.95 < latency < 1.05
        latency += processing
        np.testing.assert_allclose(fix.rel_pos, ms(t - latency) - uuv(t - latency), atol=1e-6)
        assert np.linalg.norm(fix.rel_pos - (ms(t) - uuv(t))) > 4.0
        checked += 1
    assert checked == 30 - math.ceil(3.0 + processing)


def test_usbl_noise_grows_with_range() -> None:
    sensor = UsblSensor(UsblConfig(dropout_prob=0.0), np.random.default_rng(5))
    truth = np.array([60.0, 0.0, 80.0])  # range 100 m -> sigma 0.1 + 0.005 * 100 = 0.6 m
    fixes = [sensor.step(float(t), eta(0, 0, 0), eta(*truth)) for t in range(N_STATS)]
    errors = np.array([f.rel_pos - truth for f in fixes])
    for axis in range(3):
        assert_std(errors[:, axis], 0.6)
    assert sensor.sigma_m(fixes[0]) == pytest.approx(0.6, abs=0.02)


# ---------------------------------------------------------------- optical


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.02])
def test_optical_rate_exactly_5_hz_when_visible(dt: float) -> None:
    sensor = OpticalSensor(OpticalConfig(), np.random.default_rng(6))
    steps = round(100.0 / dt)
    fixes = [sensor.step(k * dt, eta(0, 0, 5), eta(1, 0, 10)) for k in range(steps)]
    assert sum(f is not None for f in fixes) == 500


def test_optical_no_fix_when_not_visible() -> None:
    sensor = OpticalSensor(OpticalConfig(), np.random.default_rng(7))
    assert all(sensor.step(k * 0.1, eta(0, 0, 5), eta(0, 0, 2)) is None for k in range(100))


@pytest.mark.parametrize(
    ("angle_deg", "range_m", "visible"),
    [(39.5, 10.0, True), (40.5, 10.0, False), (0.0, 14.9, True), (0.0, 15.1, False)],
)
def test_optical_field_of_view_edges(angle_deg: float, range_m: float, visible: bool) -> None:
    a = math.radians(angle_deg)
    camera, lights = (0.5, 0.0, 0.3), (-1.0, 0.0, -0.4)
    sensor = OpticalSensor(OpticalConfig(), np.random.default_rng(8), camera, lights)
    uuv = eta(10, 20, 3, psi=math.pi / 2)  # heading east: body x is earth y
    cam_earth = np.array([10.0, 20.5, 3.3])
    light_earth = cam_earth + range_m * np.array([0.0, math.sin(a), math.cos(a)])
    ms = eta(*(light_earth - np.array([-1.0, 0.0, -0.4])))
    assert (sensor.step(0.0, uuv, ms) is not None) is visible


@pytest.mark.parametrize(("pitch_deg", "visible"), [(30.0, True), (39.0, True), (41.0, False)])
def test_pitched_camera_sees_a_point_below_off_axis(pitch_deg: float, visible: bool) -> None:
    sensor = OpticalSensor(OpticalConfig(), np.random.default_rng(9))
    uuv = eta(0, 0, 0, theta=math.radians(pitch_deg))
    assert (sensor.step(0.0, uuv, eta(0, 0, 5)) is not None) is visible


def test_optical_confidence_and_heading() -> None:
    cfg = OpticalConfig(noise_m=0.0, heading_noise_deg=0.0)
    sensor = OpticalSensor(cfg, np.random.default_rng(10))
    a, r = math.radians(20.0), 7.5
    ms = eta(r * math.sin(a), 0.0, r * math.cos(a), psi=3.0)
    fix = sensor.step(0.0, eta(0, 0, 0, psi=-3.0), ms)
    assert fix is not None
    assert fix.confidence == pytest.approx(0.5 * 0.75)
    assert fix.rel_heading == pytest.approx(6.0 - 2.0 * math.pi)
    np.testing.assert_allclose(fix.rel_pos, ms[:3])


angles = st.floats(-0.6, 0.6)


@settings(max_examples=150, deadline=None)
@given(
    uuv_att=st.tuples(angles, angles, st.floats(-math.pi, math.pi)),
    ms_att=st.tuples(angles, angles, st.floats(-math.pi, math.pi)),
    camera=st.tuples(*[st.floats(-2, 2)] * 3),
    lights=st.tuples(*[st.floats(-3, 3)] * 3),
    polar=st.floats(0.0, math.radians(80)),
    azimuth=st.floats(-math.pi, math.pi),
    spin=st.floats(-math.pi, math.pi),
    range_m=st.floats(0.5, 25.0),
)
def test_fov_membership_depends_only_on_the_body_frame_cone(
    uuv_att, ms_att, camera, lights, polar, azimuth, spin, range_m
) -> None:
    """Visibility and confidence are those of the camera-frame polar angle and range, for any
    attitudes and offsets, and are unchanged by a rotation about the camera axis."""
    assume(abs(polar - HALF) > 1e-6 and abs(range_m - 15.0) > 1e-6)
    uuv = eta(3.0, -4.0, 2.0, *uuv_att)
    r_uuv = rotation_matrix(*uuv_att)
    results = []
    for b in (azimuth, azimuth + spin):
        d_body = range_m * np.array(
            [math.sin(polar) * math.cos(b), math.sin(polar) * math.sin(b), math.cos(polar)]
        )
        light_earth = uuv[:3] + r_uuv @ (np.asarray(camera) + d_body)
        ms_pos = light_earth - rotation_matrix(*ms_att) @ np.asarray(lights)
        sensor = OpticalSensor(OpticalConfig(), np.random.default_rng(0), camera, lights)
        results.append(sensor.step(0.0, uuv, eta(*ms_pos, *ms_att)))
    expected = polar < HALF and range_m < 15.0
    for fix in results:
        assert (fix is not None) is expected
        if fix is not None:
            conf = (1 - polar / HALF) * (1 - 0.5 * range_m / 15.0)
            assert fix.confidence == pytest.approx(conf, abs=1e-6)


def test_optical_noise_statistics() -> None:
    sensor = OpticalSensor(OpticalConfig(), np.random.default_rng(11))
    ms = eta(1.0, -1.0, 8.0, psi=0.4)
    fixes = [sensor.step(k * 0.2, eta(0, 0, 0, psi=0.1), ms) for k in range(N_STATS)]
    errors = np.array([f.rel_pos - ms[:3] for f in fixes])
    for axis in range(3):
        assert_std(errors[:, axis], 0.03)
    assert_std(np.array([f.rel_heading - 0.3 for f in fixes]), math.radians(0.3))


def test_misidentification_events_offset_fixes_with_high_confidence() -> None:
    cfg = OpticalConfig(noise_m=0.0, heading_noise_deg=0.0, outlier_rate_hz=0.05)
    sensor = OpticalSensor(cfg, np.random.default_rng(12))
    ms = eta(0.5, 0.0, 6.0)
    fixes = [sensor.step(k * 0.1, eta(0, 0, 0), ms) for k in range(4000)]
    fixes = [f for f in fixes if f is not None]
    flagged = [f for f in fixes if f.outlier]
    clean = [f for f in fixes if not f.outlier]
    assert flagged and clean
    assert {f.confidence for f in flagged} == {clean[0].confidence}
    for f in clean:
        np.testing.assert_allclose(f.rel_pos, ms[:3])
    events: list[list[RelativeFix]] = []
    for prev, f in zip([None, *fixes], fixes, strict=False):
        if f.outlier:
            if prev is None or not prev.outlier:
                events.append([])
            events[-1].append(f)
    assert len(events) >= 5
    for event in events:
        offset = event[0].rel_pos - ms[:3]
        assert np.linalg.norm(offset) == pytest.approx(3.0)
        assert offset[2] == 0.0
        for f in event:
            np.testing.assert_allclose(f.rel_pos - ms[:3], offset)
        assert event[-1].t - event[0].t <= 2.0
        assert len(event) in (10, 11)  # a 2 s event at 5 Hz


def test_sensors_are_reproducible_from_the_seed() -> None:
    def run(seed: int) -> list[np.ndarray]:
        sensor = OpticalSensor(OpticalConfig(outlier_rate_hz=0.1), np.random.default_rng(seed))
        fixes = (sensor.step(k * 0.1, eta(0, 0, 0), eta(1, 1, 8)) for k in range(500))
        return [f.rel_pos for f in fixes if f is not None]

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


# ---------------------------------------------------------------- navigation


def test_navigation_noise_statistics() -> None:
    cfg = NavConfig()
    nav = NavigationSensor(cfg, np.random.default_rng(13))
    truth = np.linspace(-1.0, 1.0, 12)
    errors = np.array([nav.measure(truth) - truth for _ in range(N_STATS)])
    for i, sigma in enumerate(cfg.sigmas()):
        assert_std(errors[:, i], sigma)
    # the paper scenario's defaults: depth 0.01 m, rates 0.01 deg/s
    assert cfg.sigmas()[2] == 0.01 and cfg.sigmas()[11] == pytest.approx(math.radians(0.01))
    with pytest.raises(ValueError, match="12-vector"):
        nav.measure(np.zeros(6))


@pytest.mark.parametrize(
    ("cls", "kwargs"),
    [
        (UsblConfig, {"dropout_prob": 1.0}),
        (OpticalConfig, {"half_angle_deg": 120.0}),
        (NavConfig, {"depth_noise_m": -0.1}),
        (EstimatorConfig, {"reacquire_after": 0}),
    ],
)
def test_bad_configs_are_rejected(cls, kwargs) -> None:
    with pytest.raises(ValueError, match="expected"):
        cls(**kwargs)


# ---------------------------------------------------------------- estimator

V = np.array([0.1, -0.05, 0.02])
P0 = np.array([2.0, 1.0, 3.0])


def truth(t: float) -> np.ndarray:
    return P0 + V * t


def optical_run(
    est: PoseFilter,
    seed: int,
    t_end: float,
    offset_at=lambda t: np.zeros(3),
) -> tuple[list[float], list[bool], list[bool]]:
    """Feed 5 Hz optical fixes of `truth` (+ offset_at(t)); return per-fix error, flag, used."""
    rng = np.random.default_rng(seed)
    errors, flags, used = [], [], []
    for k in range(round(t_end * 5)):
        t = k * 0.2
        offset = offset_at(t)
        outlier = bool(np.any(offset != 0))
        z = truth(t) + offset + rng.normal(0, 0.03, 3)
        fix = PositionFix(t, FixSource.OPTICAL, z, 0.2 + rng.normal(0, 0.005), 0.9)
        used.append(est.update(fix, 0.03))
        errors.append(float(np.linalg.norm(est.position - truth(t))))
        flags.append(outlier)
    return errors, flags, used


DIAGONAL_3M = (3 / math.sqrt(2), 3 / math.sqrt(2), 0.0)


def event(t0: float, duration: float, offset=DIAGONAL_3M):
    return lambda t: np.asarray(offset) if t0 <= t < t0 + duration - 1e-9 else np.zeros(3)


def test_gating_rejects_a_misidentification_event() -> None:
    gated = PoseFilter(EstimatorConfig(reacquire_after=15))
    errors, flags, used = optical_run(gated, 20, 60.0, event(40.0, 2.0))
    assert sum(flags) == 10
    assert not any(u for u, f in zip(used, flags, strict=True) if f)
    assert max(errors[25:]) < 0.3
    assert gated.n_rejected < 10 + 3

    paper = PoseFilter(EstimatorConfig(gating=False))
    errors, flags, used = optical_run(paper, 20, 60.0, event(40.0, 2.0))
    assert all(used) and paper.n_rejected == 0
    assert max(e for e, f in zip(errors, flags, strict=True) if f) > 1.0


def test_default_reacquire_tradeoff() -> None:
    """The default (15 rejections) outlasts the longest misidentification of the campaigns
    (2 s at 5 Hz: 10 fixes) and adopts a jump that persists (4 s: the 16th fix)."""
    short = PoseFilter()
    errors, _, _ = optical_run(short, 21, 30.0, event(20.0, 2.0))  # 10 fixes: all rejected
    assert max(errors[25:]) < 0.3 and short.n_reacquired == 0
    long = PoseFilter()
    errors, _, _ = optical_run(long, 21, 30.0, event(20.0, 4.0))  # 20 fixes: 16th adopted
    assert long.n_reacquired >= 1
    assert max(errors) > 2.0


def test_reacquisition_after_a_real_jump() -> None:
    est = PoseFilter(EstimatorConfig(reacquire_after=5))
    jump = np.array([0.0, 3.0, 0.0])
    optical_run(est, 22, 30.0)
    rejected_before = est.n_rejected
    rng = np.random.default_rng(23)
    accepted = []
    for k in range(150, 200):
        t = k * 0.2
        z = truth(t) + jump + rng.normal(0, 0.03, 3)
        accepted.append(est.update(PositionFix(t, FixSource.OPTICAL, z, 0.2, 0.9), 0.03))
        if k >= 160:
            assert np.linalg.norm(est.position - truth(t) - jump) < 0.1
    assert accepted[:6] == [False] * 5 + [True]  # 5 rejected, then re-initialised
    assert est.n_reacquired == 1
    assert est.last_fix_time == pytest.approx(199 * 0.2)
    assert est.n_rejected - rejected_before in (5, 6)


def test_covariance_reaches_the_riccati_solution() -> None:
    """Per axis the filter is a 2-state CV filter; its steady state solves the DARE."""
    est = PoseFilter(EstimatorConfig(process_noise_acc=0.02))
    optical_run(est, 24, 40.0)
    dt, q = 0.2, 0.02
    f = np.array([[1.0, dt], [0.0, 1.0]])
    qd = q**2 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    prior = solve_discrete_are(f.T, np.array([[1.0], [0.0]]), qd, np.array([[0.03**2]]))
    gain = prior[:, 0] / (prior[0, 0] + 0.03**2)
    posterior = prior - np.outer(gain, prior[0, :])
    p = est.covariance
    for axis in range(3):
        block = p[np.ix_([axis, axis + 3], [axis, axis + 3])]
        np.testing.assert_allclose(block, posterior, rtol=1e-3)


def test_velocity_heading_and_prediction_within_their_covariance() -> None:
    est = PoseFilter()
    optical_run(est, 24, 40.0)
    vel_sigma = np.sqrt(np.diag(est.covariance)[3:])
    assert np.all(np.abs(est.velocity - V) < 4 * vel_sigma)
    assert np.all(vel_sigma < 0.025)
    assert est.heading == pytest.approx(0.2, abs=0.01)
    t_last = est.last_fix_time
    before = est.covariance
    est.predict(t_last + 10.0)
    pos_sigma = np.sqrt(np.diag(est.covariance)[:3])
    assert np.all(np.abs(est.position - truth(t_last + 10.0)) < 4 * pos_sigma)
    assert np.all(np.diag(est.covariance) > np.diag(before))


def test_relative_heading_wraps_through_pi() -> None:
    est = PoseFilter()
    rng = np.random.default_rng(25)
    for k in range(100):
        t = k * 0.2
        h_true = math.pi - 0.05 + 0.01 * t
        h = (h_true + rng.normal(0, 0.005) + math.pi) % (2 * math.pi) - math.pi
        assert est.update(PositionFix(t, FixSource.OPTICAL, truth(t), h, 0.9), 0.03)
        err = (est.heading - h_true + math.pi) % (2 * math.pi) - math.pi
        assert abs(err) < 0.02 and -math.pi <= est.heading < math.pi


def test_usbl_fixes_are_weighted_by_their_sigma() -> None:
    est = PoseFilter()
    optical_run(est, 26, 20.0)
    t = est.last_fix_time + 0.1
    est.predict(t)
    before = est.position
    assert est.update(
        PositionFix(t, FixSource.USBL, before + np.array([1.0, 0.0, 0.0]), None, 1.0), 2.0
    )
    assert np.linalg.norm(est.position - before) < 0.05
    assert est.heading is not None


def test_low_confidence_optical_fixes_are_ignored() -> None:
    est = PoseFilter()
    assert not est.initialised and est.last_fix_time is None
    with pytest.raises(RuntimeError, match="no fix"):
        _ = est.position
    assert not est.update(PositionFix(0.0, FixSource.OPTICAL, P0, 0.0, 0.29), 0.03)
    assert (est.n_accepted, est.n_rejected, est.initialised) == (0, 0, False)
    assert est.update(PositionFix(0.0, FixSource.USBL, P0, None, 1.0), 0.5)
    assert est.heading is None and est.n_accepted == 1
    assert not est.update(PositionFix(1.0, FixSource.OPTICAL, P0 + 10.0, 0.0, 0.1), 0.03)
    assert (est.n_accepted, est.n_rejected) == (1, 0)
    np.testing.assert_allclose(est.position, P0)


def test_end_to_end_optical_sensor_with_misidentifications() -> None:
    cfg = OpticalConfig(outlier_rate_hz=0.02)
    ms = eta(1.0, 0.5, 8.0)
    results = {}
    for gating in (True, False):
        sensor = OpticalSensor(cfg, np.random.default_rng(27))
        est = PoseFilter(EstimatorConfig(gating=gating, reacquire_after=15))
        worst, outliers = 0.0, 0
        for k in range(3000):
            fix = sensor.step(k * 0.1, eta(0, 0, 0), ms)
            if fix is not None:
                used = est.update(fix.in_earth_frame(eta(0, 0, 0)), sensor.sigma_m(fix))
                outliers += fix.outlier
                assert not (gating and fix.outlier and used)
                if k > 50:
                    worst = max(worst, float(np.linalg.norm(est.position - ms[:3])))
        results[gating] = (worst, outliers)
    assert results[True][1] > 0
    assert results[True][0] < 0.3
    assert results[False][0] > 1.0


# ---------------------------------------------------------------- mother-ship tracker


def test_tracker_follows_a_still_ship_in_the_earth_frame_while_the_uuv_moves() -> None:
    """Relative fixes of a still ship from a UUV crossing at 1 m/s: in the earth frame the
    ship stands still, so the estimate converges on its position with ~zero velocity (a
    relative-frame filter would report the UUV's -1 m/s); the heading is psi_ms, not the
    relative heading."""
    tracker = MothershipTracker(EstimatorConfig())
    optical = OpticalSensor(OpticalConfig(), np.random.default_rng(28))
    rng = np.random.default_rng(29)
    ship, psi_ms = np.array([10.0, -4.0, 12.0]), 0.4
    for k in range(300):
        t = 0.2 * k
        own = eta(-5.0 + 1.0 * t, 2.0, 8.0, psi=0.1 + 0.01 * t)
        rel = ship - own[:3] + rng.normal(0, 0.03, 3)
        heading = float((psi_ms - own[5] + math.pi) % (2 * math.pi) - math.pi)
        tracker.predict(t)
        tracker.fuse_optical(
            RelativeFix(t, FixSource.OPTICAL, rel, heading, 0.9), optical.config.noise_m, own
        )
    now = tracker.poses_at(t, np.array([t]), fallback_psi=0.0)[0]
    np.testing.assert_allclose(now[:3], ship, atol=0.1)
    assert abs(now[5] - psi_ms) < 0.01
    assert np.linalg.norm(tracker.filter.velocity) < 0.05  # vs 1 m/s of the relative motion
    assert abs(tracker.vertical_speed()) < 0.05
    assert tracker.optical_confidence(t) == 0.9 and tracker.optical_confidence(t + 1.0) == 0.0
    assert tracker.counts()["accepted"] == 300


@pytest.mark.parametrize("compensated", [True, False])
def test_a_stationary_ship_seen_with_constant_latency_is_estimated_without_bias(
    compensated: bool,
) -> None:
    """A UUV runs north at 1 m/s above a stationary mother ship; each USBL fix arrives 2 s
    (plus ~0.03 s of sound) after it was measured. Fused at its measurement time, with the
    vehicle's navigation of that time, the estimate is unbiased (a 1 mm noise level: within
    1 cm); fused as if measured on arrival (no navigation history) it sits 2 m ahead,
    the distance the UUV covered during the latency."""
    from uuv_casadi.guidance.mothership_tracker import MothershipTracker
    from uuv_casadi.guidance.pose_filter import EstimatorConfig

    usbl = UsblSensor(
        UsblConfig(noise_base_m=1e-3, noise_per_m=0.0, dropout_prob=0.0, processing_latency_s=2.0),
        np.random.default_rng(5),
    )
    tracker = MothershipTracker(EstimatorConfig(gating=False))
    ship = eta(50.0, 0.0, 20.0)
    ship[5] = 0.3
    for k in range(1200):  # 60 s at 20 Hz
        t = 0.05 * k
        own = eta(1.0 * t, 0.0, 5.0)
        if compensated:
            tracker.record_navigation(t, own)
        fix = usbl.step(t, own, ship)
        if fix is not None:
            assert fix.measured_t == pytest.approx(
                t - 2.0 - np.linalg.norm(ship[:3] - own[:3]) / 1500
            )
            tracker.fuse_usbl(fix, usbl.sigma_m(fix), own, ship[5])
    error = tracker.filter.position - ship[:3]
    if compensated:
        assert np.abs(error).max() < 0.01 and np.abs(tracker.filter.velocity).max() < 0.01
        assert tracker.filter.heading == pytest.approx(0.3, abs=1e-3)
    else:
        assert error[0] == pytest.approx(2.0, abs=0.1)  # the latency's bias


def _fixes(n: int, seed: int = 31) -> list[PositionFix]:
    rng = np.random.default_rng(seed)
    return [
        PositionFix(0.2 * k, FixSource.OPTICAL, truth(0.2 * k) + rng.normal(0, 0.03, 3), 0.1, 0.9)
        for k in range(n)
    ]


def test_a_late_fix_is_fused_where_it_belongs() -> None:
    """Fix 20 delivered after fixes 21-23: the filter returns, fuses it, re-fuses those, and
    ends where it would have in time order (to rounding); counted once each."""
    fixes = _fixes(40)
    in_order = PoseFilter(EstimatorConfig(gating=False))
    for fix in fixes:
        in_order.update(fix, 0.03)
    late = PoseFilter(EstimatorConfig(gating=False))
    for fix in [*fixes[:20], *fixes[21:24], fixes[20], *fixes[24:]]:
        late.update(fix, 0.03)
    np.testing.assert_allclose(late.position, in_order.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(late.covariance, in_order.covariance, rtol=0, atol=1e-15)
    assert late.n_accepted == in_order.n_accepted == 40 and late.n_late == 1
    stale = PoseFilter(EstimatorConfig(gating=False, history_s=1.0))
    for fix in fixes:
        stale.update(fix, 0.03)
    assert not stale.update(fixes[2], 0.03) and stale.n_too_old == 1  # older than its history


def test_a_filter_pickles_mid_run_and_goes_on_identically() -> None:
    """A filter is plain data (its CasADi kernel's buffers are dropped and rebuilt): a copy
    taken after 20 fixes fuses the next 20 exactly like the original."""
    import pickle

    fixes = _fixes(40)
    original = PoseFilter(EstimatorConfig())
    for fix in fixes[:20]:
        original.update(fix, 0.03)
    copy = pickle.loads(pickle.dumps(original))
    for fix in fixes[20:]:
        assert original.update(fix, 0.03) == copy.update(fix, 0.03)
    np.testing.assert_array_equal(copy.position, original.position)
    np.testing.assert_array_equal(copy.covariance, original.covariance)


def test_a_restart_starts_at_rest_and_a_starved_gate_restarts_early() -> None:
    est = PoseFilter(EstimatorConfig(reacquire_after=100, reacquire_after_s=2.0))
    moving = [PositionFix(0.2 * k, FixSource.OPTICAL, np.array([0.5 * 0.2 * k, 0, 0]), None, 0.9)
              for k in range(100)]  # fmt: skip
    for fix in moving:
        est.update(fix, 0.01)
    assert est.velocity[0] == pytest.approx(0.5, abs=0.01)
    far = np.array([30.0, 5.0, 0.0])
    t0 = moving[-1].t
    rejected = [est.update(PositionFix(t0 + 0.2 * k, FixSource.OPTICAL, far, None, 0.9), 0.01)
                for k in range(1, 13)]  # fmt: skip
    assert rejected[:10] == [False] * 10 and rejected[10]  # > 2 s without an accepted fix
    assert est.n_reacquired == 1 and np.allclose(est.position, far)
    np.testing.assert_array_equal(est.velocity, 0.0)  # the old 0.5 m/s is not carried over


def test_nis_of_a_consistent_filter_is_one_per_degree_of_freedom() -> None:
    """Truth drawn from the filter's own model (white acceleration 0.05 m/s^2, 0.03 m
    noise): the mean NIS per degree of freedom is 1 (0.036 standard error on ~500 fixes;
    tolerance 0.15) and 5 % exceed the 95 % bound (tolerance 3 points)."""
    rng = np.random.default_rng(41)
    q, sigma, dt = 0.05, 0.03, 0.2
    est = PoseFilter(EstimatorConfig(gating=False, process_noise_acc=q))
    f = np.block([[np.eye(3), dt * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]])
    qd = q**2 * np.block([[dt**3 / 3 * np.eye(3), dt**2 / 2 * np.eye(3)],
                          [dt**2 / 2 * np.eye(3), dt * np.eye(3)]])  # fmt: skip
    chol = np.linalg.cholesky(qd)
    state = np.zeros(6)
    for k in range(520):
        state = f @ state + chol @ rng.normal(size=6)
        z = state[:3] + rng.normal(0, sigma, 3)
        est.update(PositionFix(dt * k, FixSource.OPTICAL, z, None, 0.9), sigma)
    est._nis = est._nis[20:]  # the start-up transient
    summary = est.consistency()
    assert summary["fixes"] == 499  # the first fix starts the filter: no innovation
    assert summary["nis_per_dof_mean"] == pytest.approx(1.0, abs=0.15)
    assert summary["nis_above_95"] == pytest.approx(0.05, abs=0.03)


def test_a_per_axis_noise_weights_each_axis_by_its_own_variance() -> None:
    """Two fixes at one time: per axis the estimate is the inverse-variance weighted mean
    (first fix 0.1 m; second 0.1, 0.01 and 1 m), and a scalar noise equals it given per axis."""
    first, second = np.array([1.0, 2.0, 3.0]), np.array([2.0, 4.0, 6.0])
    s1, s2 = np.full(3, 0.1), np.array([0.1, 0.01, 1.0])
    est = PoseFilter(EstimatorConfig(gating=False))
    est.update(PositionFix(0.0, FixSource.OPTICAL, first, None, 0.9), s1)
    est.update(PositionFix(0.0, FixSource.OPTICAL, second, None, 0.9), s2)
    weight = s1**2 / (s1**2 + s2**2)
    np.testing.assert_allclose(est.position, first + weight * (second - first), rtol=1e-12)
    np.testing.assert_allclose(np.diag(est.covariance)[:3], weight * s2**2, rtol=1e-12)
    scalar, per_axis = PoseFilter(), PoseFilter()
    for fix in _fixes(30):
        scalar.update(fix, 0.03)
        per_axis.update(fix, np.full(3, 0.03))
    np.testing.assert_array_equal(scalar.position, per_axis.position)
    assert not PoseFilter().update(_fixes(1)[0], np.array([0.03, 0.03]))  # wrong shape


@pytest.mark.parametrize("with_navigation", [True, False])
def test_fix_noise_includes_the_navigation_the_fix_reaches_the_earth_frame_through(
    with_navigation: bool,
) -> None:
    """A still ship seen by a 5 mm camera from a UUV whose navigation has 2 cm (1 cm in
    depth) white noise: the earth-frame fix carries both. With navigation_in_fix_noise the
    filter is consistent (NIS 1 per degree of freedom; 0.03 standard error on 1000 fixes,
    tolerance 0.1), its 4-sigma gate rejects ~0.1 % of true fixes and the estimate is
    within 4 of its sigmas; with the camera's noise alone it sees 4-sigma innovations,
    rejects most fixes and re-initialises on true ones."""
    nav_config = NavConfig(position_noise_m=0.02, depth_noise_m=0.01)
    navigation = NavigationSensor(nav_config, np.random.default_rng(51))
    tracker = MothershipTracker(EstimatorConfig(navigation_in_fix_noise=with_navigation))
    optical = OpticalSensor(OpticalConfig(noise_m=0.005), np.random.default_rng(52))
    rng = np.random.default_rng(53)
    ship = np.array([3.0, 2.0, 5.0])
    sigma = nav_config.position_sigma_m()
    for k in range(1001):
        t = 0.2 * k
        true_own = eta(2.9, 2.1, 4.5, psi=0.2)
        own = navigation.measure(np.concatenate([true_own, np.zeros(6)]))[:6]
        rel = ship - true_own[:3] + rng.normal(0, 0.005, 3)
        fix = RelativeFix(t, FixSource.OPTICAL, rel, None, 0.9)
        tracker.predict(t)
        tracker.fuse_optical(fix, optical.sigma_m(fix), own, sigma)
    counts = tracker.counts()
    if with_navigation:
        assert counts["rejected"] <= 5 and counts["reacquired"] == 0
        assert counts["consistency"]["nis_per_dof_mean"] == pytest.approx(1.0, abs=0.1)
        error, variance = tracker.filter.position - ship, np.diag(tracker.filter.covariance)
        assert (np.abs(error) < 4 * np.sqrt(variance[:3])).all()
        np.testing.assert_allclose(tracker.fix_sigma(0.005, sigma), np.hypot(0.005, sigma))
    else:
        assert counts["rejected"] > 500 and counts["reacquired"] > 0  # on true fixes
        assert tracker.fix_sigma(0.005, sigma) == 0.005


def test_a_fix_measured_before_the_first_tick_maps_with_the_oldest_navigation() -> None:
    """Sensor ticks start at 0.05 s; the UUV runs at 1 m/s over a still ship and each USBL fix
    describes the geometry 2 s before it arrives, the sensor clamping it to its first tick.
    The tracker clamps its navigation there too, so every early fix lands on the ship
    (1 mm noise: within 1 cm); the latest navigation instead puts the second fix ~1 m off."""
    usbl = UsblSensor(
        UsblConfig(noise_base_m=1e-3, noise_per_m=0.0, dropout_prob=0.0, processing_latency_s=2.0),
        np.random.default_rng(54),
    )
    tracker = MothershipTracker(EstimatorConfig(gating=False))
    ship = eta(10.0, 0.0, 20.0)
    fused = 0
    for k in range(1, 62):
        t = 0.05 * k
        own = eta(1.0 * t, 0.0, 5.0)
        tracker.record_navigation(t, own)
        fix = usbl.step(t, own, ship)
        if fix is not None:
            mapped = tracker.navigation_at(fix.time_measured, own)
            np.testing.assert_allclose(mapped[:3] + fix.rel_pos, ship[:3], atol=0.01)
            tracker.fuse_usbl(fix, usbl.sigma_m(fix), own, 0.0)
            fused += 1
            np.testing.assert_allclose(tracker.filter.position, ship[:3], atol=0.01)
    assert fused == 4  # at 0.05, 1.05, 2.05 and 3.05 s: the first two measured before 0.05 s
    np.testing.assert_array_equal(tracker.navigation_at(-1.0, ship), eta(0.05, 0.0, 5.0))
    np.testing.assert_array_equal(tracker.navigation_at(99.0, ship), ship)
