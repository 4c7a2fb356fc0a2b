"""Simulated guidance sensors: USBL (long range), optical camera (close range), own-ship nav.

Each sensor is stepped every simulation step with the true geometry at time t and returns a
`RelativeFix` only when a fix is due at its rate and the geometry allows one. Frames: NED
earth frame, body frame x forward / y starboard / z down; eta = [x, y, z, phi, theta, psi]
(m, rad). Randomness comes only from the `numpy.random.Generator` each sensor is given.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from uuv_casadi.config import require
from uuv_casadi.frames import Vector, body_point_earth, rotation_matrix, wrap_angle
from uuv_casadi.guidance.pose_filter import FixSource, PositionFix
from uuv_casadi.model.layout import ETA, NAVIGATION


@dataclass(frozen=True)
class RelativeFix:
    """One guidance fix.

    `t` is the delivery time (s) and `measured_t` the time the fix describes (None: t). A
    USBL receiver knows it: the ping's two-way travel time and its own processing delay.
    `rel_pos` is the earth-frame position of the mother ship's reference point minus the
    UUV's position (m), at measured_t. `rel_heading` is psi_ms - psi_uuv wrapped to
    [-pi, pi) (rad, optical only); `ship_heading` the mother ship's heading reported over
    the acoustic link (rad, earth, USBL only). `outlier` is the simulation's ground truth
    (misidentified light array), for tests only.
    """

    t: float
    source: FixSource
    rel_pos: np.ndarray
    rel_heading: float | None
    confidence: float
    outlier: bool = False
    measured_t: float | None = None
    ship_heading: float | None = None

    @property
    def time_measured(self) -> float:
        return self.t if self.measured_t is None else self.measured_t

    def in_earth_frame(self, own_eta: Vector) -> PositionFix:
        """The mother ship's point and heading in the earth frame at the measurement time,
        given own pose eta at that time."""
        heading = (
            None if self.rel_heading is None else wrap_angle(self.rel_heading + own_eta[ETA["psi"]])
        )
        position = np.asarray(self.rel_pos) + np.asarray(own_eta)[ETA.position]
        return PositionFix(self.time_measured, self.source, position, heading, self.confidence)


class _RateClock:
    """Fires at t0 + k / rate_hz (t0 = first call); at most once per call, missed ticks skip."""

    def __init__(self, rate_hz: float) -> None:
        self._period = 1.0 / rate_hz
        self._t0: float | None = None
        self._k = 0

    def due(self, t: float) -> bool:
        if self._t0 is None:
            self._t0 = t
        elapsed = (t - self._t0) / self._period
        if elapsed + 1e-6 < self._k:
            return False
        self._k = math.floor(elapsed + 1e-6) + 1
        return True


@dataclass(frozen=True)
class UsblConfig:
    """USBL acoustic positioning: 1-sigma noise per axis = noise_base_m + noise_per_m * range;
    a fix describes the geometry range / sound_speed_m_s + processing_latency_s [s] before
    it is delivered (the acoustic travel time, then the transceiver's processing). No fix is
    delivered inside an outage window [start, end) of `outages_s` (s of simulated time: a
    blocked acoustic path, a transponder reset)."""

    rate_hz: float = 1.0
    noise_base_m: float = 0.1
    noise_per_m: float = 0.005
    sound_speed_m_s: float = 1500.0
    dropout_prob: float = 0.05
    max_range_m: float = 2000.0
    processing_latency_s: float = 0.0
    outages_s: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        require(self.rate_hz > 0, "rate_hz", "expected a positive rate")
        for start, end in self.outages_s:
            window = [start, end]
            require(
                0 <= start < end,
                "outages_s",
                f"expected windows [start, end] s with 0 <= start < end, got {window}",
            )
        require(
            0 <= self.processing_latency_s <= 10.0,
            "processing_latency_s",
            "expected a latency in [0, 10] s",
        )
        require(self.noise_base_m >= 0, "noise_base_m", "expected a noise >= 0")
        require(self.noise_per_m >= 0, "noise_per_m", "expected a noise >= 0")
        require(self.sound_speed_m_s > 0, "sound_speed_m_s", "expected a positive speed")
        require(0 <= self.dropout_prob < 1, "dropout_prob", "expected a probability in [0, 1)")
        require(self.max_range_m > 0, "max_range_m", "expected a positive range")

    def sigma_m(self, range_m: float) -> float:
        """1-sigma position noise per axis (m) at slant range `range_m` (m)."""
        return self.noise_base_m + self.noise_per_m * range_m


class UsblSensor:
    """USBL on the UUV hearing a transponder fixed on the mother ship.

    Valid only while the UUV is above the transponder (UUV depth < transponder depth) and
    within max_range. Latency = range(t) / sound_speed + processing_latency_s with the range
    taken at delivery time t; the delivered fix is the relative geometry at t - latency,
    linearly interpolated in a short history (clamped to the oldest sample at the start).
    """

    def __init__(
        self,
        config: UsblConfig,
        rng: np.random.Generator,
        transponder_offset_ms_body: Vector = (0.0, 0.0, 0.0),
    ) -> None:
        self.config = config
        self._rng = rng
        self._offset = np.asarray(transponder_offset_ms_body, dtype=float)
        self._clock = _RateClock(config.rate_hz)
        self._history: deque[tuple[float, np.ndarray, float]] = deque()
        self._keep_s = (
            config.max_range_m / config.sound_speed_m_s + config.processing_latency_s + 1.0
        )

    def sigma_m(self, fix: RelativeFix) -> float:
        """Noise to give the estimator for `fix`, with |rel_pos| standing in for the range."""
        with np.errstate(over="ignore"):  # an absurd fix gives inf; the filter rejects it
            return self.config.sigma_m(float(np.linalg.norm(fix.rel_pos)))

    def step(
        self,
        t: float,
        uuv_eta: Vector,
        ms_eta: Vector,
        ms_point_earth: Vector | None = None,
    ) -> RelativeFix | None:
        """Record the truth at t (s); return a fix if one is due and valid, else None.

        `ms_point_earth` is the mother-ship point the fix reports (default: ms_eta[:3]).
        """
        uuv_eta = np.asarray(uuv_eta, dtype=float)
        point = np.asarray(ms_eta if ms_point_earth is None else ms_point_earth, float)[:3]
        self._record(t, point - uuv_eta[ETA.position], float(np.asarray(ms_eta)[ETA["psi"]]))
        if not self._clock.due(t) or any(a <= t < b for a, b in self.config.outages_s):
            return None
        transponder = body_point_earth(ms_eta, self._offset)
        range_m = float(np.linalg.norm(transponder - uuv_eta[ETA.position]))
        if uuv_eta[ETA["z"]] >= transponder[2] or range_m > self.config.max_range_m:
            return None
        if self._rng.random() < self.config.dropout_prob:
            return None
        latency = range_m / self.config.sound_speed_m_s + self.config.processing_latency_s
        rel, heading = self._delayed(t - latency)
        rel = rel + self._rng.normal(0.0, self.config.sigma_m(range_m), 3)
        return RelativeFix(
            t=t, source=FixSource.USBL, rel_pos=rel, rel_heading=None, confidence=1.0,
            measured_t=t - latency, ship_heading=heading,
        )  # fmt: skip

    def _record(self, t: float, rel: np.ndarray, ship_heading: float) -> None:
        self._history.append((t, rel, ship_heading))
        while len(self._history) > 2 and self._history[1][0] <= t - self._keep_s:
            self._history.popleft()

    def _delayed(self, t_past: float) -> tuple[np.ndarray, float]:
        """(relative position, the ship's heading) at t_past, interpolated linearly."""
        times = np.array([s[0] for s in self._history])
        rels = np.array([s[1] for s in self._history])
        headings = np.unwrap([s[2] for s in self._history])
        rel = np.array([np.interp(t_past, times, rels[:, i]) for i in range(3)])
        return rel, wrap_angle(float(np.interp(t_past, times, headings)))


@dataclass(frozen=True)
class OpticalConfig:
    """Downward camera seeing the mother ship's light array; misidentifications are Poisson."""

    rate_hz: float = 5.0
    half_angle_deg: float = 40.0
    max_range_m: float = 15.0
    noise_m: float = 0.03
    heading_noise_deg: float = 0.3
    outlier_rate_hz: float = 0.0
    outlier_size_m: float = 3.0
    outlier_duration_s: float = 2.0

    def __post_init__(self) -> None:
        require(self.rate_hz > 0, "rate_hz", "expected a positive rate")
        require(0 < self.half_angle_deg < 90, "half_angle_deg", "expected an angle in (0, 90) deg")
        require(self.max_range_m > 0, "max_range_m", "expected a positive range")
        require(self.noise_m >= 0, "noise_m", "expected a noise >= 0")
        require(self.heading_noise_deg >= 0, "heading_noise_deg", "expected a noise >= 0")
        require(self.outlier_rate_hz >= 0, "outlier_rate_hz", "expected a rate >= 0")
        require(self.outlier_size_m >= 0, "outlier_size_m", "expected a size >= 0 (m)")
        require(self.outlier_duration_s > 0, "outlier_duration_s", "expected a duration > 0")

    @property
    def half_angle_rad(self) -> float:
        return math.radians(self.half_angle_deg)

    @property
    def heading_noise_rad(self) -> float:
        return math.radians(self.heading_noise_deg)


class OpticalSensor:
    """Camera at `camera_offset_body` on the UUV looking along +z body at a light array at
    `target_offset_ms_body` on the mother ship.

    Visible iff the camera-to-lights vector in the UUV body frame is within half_angle of
    +z body and no longer than max_range. confidence = (1 - angle / half_angle) *
    (1 - 0.5 * range / max_range). A misidentification event (Poisson, outlier_rate_hz)
    offsets every fix by one random horizontal vector of norm outlier_size_m for
    outlier_duration_s while the confidence stays as high as for a true fix.
    """

    def __init__(
        self,
        config: OpticalConfig,
        rng: np.random.Generator,
        camera_offset_body: Vector = (0.0, 0.0, 0.0),
        target_offset_ms_body: Vector = (0.0, 0.0, 0.0),
    ) -> None:
        self.config = config
        self._rng = rng
        self._camera = np.asarray(camera_offset_body, dtype=float)
        self._target = np.asarray(target_offset_ms_body, dtype=float)
        self._clock = _RateClock(config.rate_hz)
        self._next_event_t: float | None = None
        self._event_end_t = -math.inf
        self._event_offset = np.zeros(3)

    def sigma_m(self, fix: RelativeFix) -> float:
        """Noise to give the estimator for `fix` (m, per axis)."""
        return self.config.noise_m

    def look(self, uuv_eta: Vector, ms_eta: Vector) -> tuple[float, float]:
        """(angle off the optical axis in rad, range in m) from the camera to the lights."""
        uuv_eta = np.asarray(uuv_eta, dtype=float)
        to_lights = body_point_earth(ms_eta, self._target) - body_point_earth(uuv_eta, self._camera)
        in_body = rotation_matrix(*uuv_eta[ETA.index(("phi", "theta", "psi"))]).T @ to_lights
        range_m = float(np.linalg.norm(in_body))
        if range_m == 0.0:
            return 0.0, 0.0
        return math.acos(max(-1.0, min(1.0, in_body[2] / range_m))), range_m

    def step(
        self,
        t: float,
        uuv_eta: Vector,
        ms_eta: Vector,
        ms_point_earth: Vector | None = None,
    ) -> RelativeFix | None:
        """Return a fix if one is due at t (s) and the lights are in view, else None.

        `ms_point_earth` is the mother-ship point the fix reports (default: ms_eta[:3]).
        """
        outlier = self._in_event(t)
        if not self._clock.due(t):
            return None
        angle, range_m = self.look(uuv_eta, ms_eta)
        cfg = self.config
        if angle > cfg.half_angle_rad or range_m > cfg.max_range_m:
            return None
        uuv_eta = np.asarray(uuv_eta, dtype=float)
        ms_eta = np.asarray(ms_eta, dtype=float)
        point = (
            ms_eta[ETA.position] if ms_point_earth is None else np.asarray(ms_point_earth, float)
        )
        rel = point - uuv_eta[ETA.position] + self._rng.normal(0.0, cfg.noise_m, 3)
        if outlier:
            rel = rel + self._event_offset
        heading = wrap_angle(
            ms_eta[ETA["psi"]] - uuv_eta[ETA["psi"]] + self._rng.normal(0.0, cfg.heading_noise_rad)
        )
        confidence = (1.0 - angle / cfg.half_angle_rad) * (1.0 - 0.5 * range_m / cfg.max_range_m)
        return RelativeFix(t, FixSource.OPTICAL, rel, heading, confidence, outlier)

    def _in_event(self, t: float) -> bool:
        """Advance the misidentification process to t; True while an event is active."""
        cfg = self.config
        if cfg.outlier_rate_hz <= 0.0:
            return False
        if self._next_event_t is None:
            self._next_event_t = t + self._rng.exponential(1.0 / cfg.outlier_rate_hz)
        if t >= self._next_event_t:
            bearing = self._rng.uniform(0.0, 2.0 * math.pi)
            self._event_offset = cfg.outlier_size_m * np.array(
                [math.cos(bearing), math.sin(bearing), 0.0]
            )
            self._event_end_t = self._next_event_t + cfg.outlier_duration_s
            self._next_event_t = self._event_end_t + self._rng.exponential(
                1.0 / cfg.outlier_rate_hz
            )
        return t < self._event_end_t


@dataclass(frozen=True)
class NavConfig:
    """Own-ship navigation (INS/DVL/depth sensor) 1-sigma noise per component (defaults:
    the paper scenario's, configs/paper_docking.yaml)."""

    position_noise_m: float = 0.02
    depth_noise_m: float = 0.01
    attitude_noise_deg: float = 0.02
    velocity_noise_m_s: float = 0.005
    rate_noise_deg_s: float = 0.01

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            require(value >= 0, name, "expected a noise >= 0")

    def position_sigma_m(self) -> np.ndarray:
        """1-sigma of the navigated position [x, y, z] (m)."""
        return np.array([self.position_noise_m, self.position_noise_m, self.depth_noise_m])

    def sigmas(self) -> np.ndarray:
        """1-sigma per component of the `NAVIGATION` layout [eta; nu] (m, rad, m/s, rad/s)."""
        pos, att = self.position_noise_m, math.radians(self.attitude_noise_deg)
        vel, rate = self.velocity_noise_m_s, math.radians(self.rate_noise_deg_s)
        sigma = {"x": pos, "y": pos, "z": self.depth_noise_m, "phi": att, "theta": att}
        sigma.update(psi=att, u=vel, v=vel, w=vel, p=rate, q=rate, r=rate)
        return np.array([sigma[name] for name in NAVIGATION.names])


class NavigationSensor:
    """Own-ship navigation: a noisy copy of the true state in the `NAVIGATION` layout
    [eta; nu] (white Gaussian)."""

    def __init__(self, config: NavConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._sigmas = config.sigmas()

    def measure(self, state: Vector) -> np.ndarray:
        """Return state + noise for the true state (`NAVIGATION` layout)."""
        state = np.asarray(state, dtype=float)
        if state.shape != (NAVIGATION.size,):
            raise ValueError(f"expected a {NAVIGATION.size}-vector state, got {state.shape}")
        return state + self._rng.normal(0.0, 1.0, NAVIGATION.size) * self._sigmas

    def measure_many(self, states: np.ndarray) -> np.ndarray:
        """`measure` of each row of states (N x 12), in one draw: the same numbers as N
        calls in order."""
        states = np.asarray(states, dtype=float)
        if states.ndim != 2 or states.shape[1] != NAVIGATION.size:
            raise ValueError(f"expected N x {NAVIGATION.size} states, got {states.shape}")
        return states + self._rng.normal(0.0, 1.0, states.shape) * self._sigmas
