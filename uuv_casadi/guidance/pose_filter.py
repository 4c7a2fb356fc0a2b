"""A pose Kalman filter fusing USBL and optical fixes, with innovation gating.

Two decoupled constant-velocity (white-acceleration) filters on one tracked point, in
whatever frame its fixes are given: the position [px, py, pz, vx, vy, vz] (m, m/s) and the
heading [psi, its rate] (rad, rad/s). The mission tracks the mother ship in the earth frame
(`guidance.mothership_tracker`). The heading filter starts with the first fix that carries
a heading. Gating rejects a fix whose Mahalanobis innovation distance exceeds gate_sigma;
the paper's filter (gating=False) takes every fix, which is how a misidentified light
array pulled its estimate off in the failed sea trial.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import Enum

import casadi as ca
import numpy as np

from uuv_casadi.buffered import BufferedCall
from uuv_casadi.config import require, require_range
from uuv_casadi.frames import wrap_angle

#: A fix farther than this from the origin of its frame is not a measurement [m].
MAX_POSITION_M = 1e6
#: The 95 % quantiles of the chi-square distribution with 3 and 4 degrees of freedom.
CHI2_95 = {3: 7.814727903251178, 4: 9.487729036781154}


class FixSource(str, Enum):
    USBL = "usbl"
    OPTICAL = "optical"


@dataclass(frozen=True)
class PositionFix:
    """One fix of the tracked point: the time t [s] it describes (its measurement time),
    position [m] and optionally the heading [rad, wrapped] in the filter's frame, and the
    sensor's confidence in [0, 1]."""

    t: float
    source: FixSource
    position_m: np.ndarray
    heading_rad: float | None
    confidence: float = 1.0


@dataclass(frozen=True)
class EstimatorConfig:
    """Filter tuning.

    gate_sigma: a fix is rejected when sqrt(y' S^-1 y) > gate_sigma, y the innovation
    (position, plus heading when both fix and filter have one) and S its covariance.
    process_noise_acc (m/s^2) and heading_process_noise_acc (rad/s^2): white-acceleration
    spectral densities. min_confidence: optical fixes below it are ignored, not counted.
    reacquire_after: after this many consecutive rejected fixes the next one failing the gate
    re-initialises the filter instead. The tradeoff: a real jump (a biased USBL estimate
    meeting the first optical fixes, a diverged prediction after a long gap) is accepted after
    reacquire_after + 1 fixes (3.2 s at 5 Hz with the default 15), but an outlier event that
    lasts longer than that is adopted as the truth. Choose it above the longest expected
    misidentification (outlier_duration_s * optical rate) when that matters more.
    reacquire_after_s: a fix failing the gate also re-initialises the filter when no fix has
    been accepted for this long (dropouts make fixes rare; waiting for reacquire_after of
    them could outlast the mission's guidance-loss limit).
    heading_sigma_rad: heading noise used when `update` is not given one.
    init_*: 1-sigma of the states a fix does not measure, when the filter (re)starts; a
    restart starts at rest (a velocity learned before the jump is not kept).
    history_s: how far back a late fix (measured before the filter's time: acoustic
    latency) is fused at its measurement time, the later fixes re-fused after it.
    navigation_in_fix_noise: a relative fix reaches the filter's (earth) frame through own
    navigation (`MothershipTracker`), so its noise per axis is the sensor's and the
    navigation position's in quadrature. False (the paper's filter) takes the sensor's
    alone: consistent only while it dominates; a camera finer than the navigation then
    looks 4 sigma off and the gate rejects it.
    """

    gating: bool = True
    gate_sigma: float = 4.0
    process_noise_acc: float = 0.002
    min_confidence: float = 0.3
    reacquire_after: int = 15
    heading_process_noise_acc: float = math.radians(0.05)
    heading_sigma_rad: float = math.radians(0.3)
    init_vel_sigma_m_s: float = 0.5
    init_heading_rate_sigma_rad_s: float = math.radians(1.0)
    reacquire_after_s: float = 5.0
    history_s: float = 15.0
    navigation_in_fix_noise: bool = False

    def __post_init__(self) -> None:
        require(self.reacquire_after_s > 0, "reacquire_after_s", "expected a positive time (s)")
        require(0 <= self.history_s <= 120, "history_s", "expected a time in [0, 120] s")
        require(self.gate_sigma > 0, "gate_sigma", "expected a positive gate")
        require(self.process_noise_acc >= 0, "process_noise_acc", "expected a noise >= 0")
        require(0 <= self.min_confidence <= 1, "min_confidence", "expected a value in [0, 1]")
        require(self.reacquire_after >= 1, "reacquire_after", "expected an integer >= 1")
        require(self.heading_process_noise_acc >= 0, "heading_process_noise_acc", "expected >= 0")
        require(self.heading_sigma_rad > 0, "heading_sigma_rad", "expected a positive noise")
        require(self.init_vel_sigma_m_s > 0, "init_vel_sigma_m_s", "expected a positive sigma")
        require(
            self.init_heading_rate_sigma_rad_s > 0,
            "init_heading_rate_sigma_rad_s",
            "expected a positive sigma",
        )
        require_range(self.gate_sigma, "gate_sigma", 1e-3, 1e3)
        require(self.reacquire_after <= 10_000, "reacquire_after", "expected <= 10000")
        for name in ("process_noise_acc", "heading_process_noise_acc"):
            require_range(getattr(self, name), name, 0.0, 100.0)
        for name in ("heading_sigma_rad", "init_vel_sigma_m_s", "init_heading_rate_sigma_rad_s"):
            require_range(getattr(self, name), name, 1e-9, 100.0)


def _cv_symbolic(dt: ca.SX, n_axes: int, acc_noise: ca.SX) -> tuple[ca.SX, ca.SX]:
    """F and Q of n_axes decoupled constant-velocity (white-acceleration) axes over dt,
    state [positions, velocities], in CasADi symbols."""
    eye, zero = ca.SX.eye(n_axes), ca.SX.zeros(n_axes, n_axes)
    f = ca.blockcat([[eye, dt * eye], [zero, eye]])
    a = acc_noise**2
    q = a * ca.blockcat([[dt**3 / 3 * eye, dt**2 / 2 * eye], [dt**2 / 2 * eye, dt * eye]])
    return f, q


def _joseph_symbolic(p: ca.SX, k: ca.SX, r: ca.SX) -> ca.SX:
    """Joseph-form covariance update for a measurement of the first k.shape[1] states:
    (I - K H) P (I - K H)' + K R K' with H = [I 0] (symmetric and positive whatever the
    gain's round-off)."""
    a = ca.SX.eye(p.shape[0]) - ca.horzcat(k, ca.SX.zeros(p.shape[0], p.shape[0] - k.shape[1]))
    return a @ p @ a.T + k @ r @ k.T


def _wrap_symbolic(angle: ca.SX) -> ca.SX:
    """`wrap_angle` in CasADi symbols: [-pi, pi)."""
    return angle - 2 * math.pi * ca.floor((angle + math.pi) / (2 * math.pi))


#: The fusion kernel's packed input: state, covariance (column-major), heading state and
#: covariance, the step to the fix, the fix's position, noise per axis and heading, the
#: noise levels.
_FUSION_IN = {"x": 6, "p": 36, "h": 2, "ph": 4, "dt": 1, "z": 3, "sigma": 3,
              "heading": 1, "hs": 1, "q": 1, "qh": 1}  # fmt: skip


@functools.cache
def _fusion_function() -> ca.Function:
    """One fix's arithmetic as one CasADi Function (built once per process): the
    prediction over dt, the innovation's squared Mahalanobis distances (position; heading
    as its innovation and variance), and the Joseph-form update of both filters. The
    filter decides what to keep (gating, restarts) in Python."""
    args = ca.SX.sym("args", sum(_FUSION_IN.values()))
    parts, start = {}, 0
    for name, size in _FUSION_IN.items():
        parts[name], start = args[start : start + size], start + size
    x, p = parts["x"], ca.reshape(parts["p"], 6, 6)
    h, ph = parts["h"], ca.reshape(parts["ph"], 2, 2)
    f, q = _cv_symbolic(parts["dt"], 3, parts["q"])
    fh, qh = _cv_symbolic(parts["dt"], 1, parts["qh"])
    x, p = f @ x, f @ p @ f.T + q
    h = fh @ h
    h = ca.vertcat(_wrap_symbolic(h[0]), h[1])
    ph = fh @ ph @ fh.T + qh
    r = ca.diag(parts["sigma"] ** 2)
    y = parts["z"] - x[:3]
    s_inv = ca.inv(p[:3, :3] + r)
    d2 = ca.dot(y, s_inv @ y)
    yh = _wrap_symbolic(parts["heading"] - h[0])
    sh = ph[0, 0] + parts["hs"] ** 2
    k = p[:, :3] @ s_inv
    kh = ph[:, 0] / sh
    h_new = h + kh * yh
    updated = ca.vertcat(
        x + k @ y, ca.vec(_joseph_symbolic(p, k, r)),
        ca.vertcat(_wrap_symbolic(h_new[0]), h_new[1]),
        ca.vec(_joseph_symbolic(ph, kh, parts["hs"] ** 2)),
    )  # fmt: skip
    predicted = ca.vertcat(x, ca.vec(p), h, ca.vec(ph))
    return ca.Function(
        "pose_fusion", [args], [predicted, ca.vertcat(d2, yh, sh), updated],
        ["args"], ["predicted", "gate", "updated"],
    )  # fmt: skip


class PoseFilter:
    """Constant-velocity Kalman filter on one point's position and heading.

    Call `update(fix, sigma)` with each fix (sigma: the fix's 1-sigma position noise, m, one
    for every axis, e.g. `UsblSensor.sigma_m`, or one per axis); it predicts to fix.t first.
    Call `predict(t)` before reading the estimate at a time without a fix. The first fix
    initialises the filter.
    Counters: n_accepted (including the first), n_rejected (failed the gate, not used),
    n_reacquired (re-initialisations), n_invalid (a non-finite or absurd fix, or
    noise: never used, whatever the gating) and n_low_confidence (camera fixes below
    `min_confidence`: ignored before the gate).
    """

    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self.config = EstimatorConfig() if config is None else config
        self._t: float | None = None
        self._x = np.zeros(6)
        self._p = np.zeros((6, 6))
        self._h: np.ndarray | None = None
        self._ph = np.zeros((2, 2))
        self._last_fix_time: float | None = None
        self._consecutive_rejected = 0
        self._history: list[tuple[PositionFix, np.ndarray, float | None, tuple]] = []
        self._nis: list[tuple[float, int]] = []  # (y' S^-1 y, dof) of each accepted fix
        self._kernel: BufferedCall | None = None  # `_fusion_function`, on this filter's buffers
        self.n_late = 0  # fixes fused at their (earlier) measurement time
        self.n_too_old = 0  # fixes measured before the kept history: dropped
        self.n_accepted = 0
        self.n_rejected = 0
        self.n_reacquired = 0
        self.n_invalid = 0
        self.n_low_confidence = 0  # camera fixes below min_confidence: ignored, not gated

    def __getstate__(self) -> dict:
        """Plain data: the kernel's buffers do not pickle (rebuilt on the next fix)."""
        return {**self.__dict__, "_kernel": None}

    @property
    def initialised(self) -> bool:
        return self._t is not None

    @property
    def position(self) -> np.ndarray:
        """Position (m), in the fixes' frame."""
        self._require_initialised()
        return self._x[:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Rate of the position (m/s)."""
        self._require_initialised()
        return self._x[3:].copy()

    @property
    def heading(self) -> float | None:
        """Heading (rad, [-pi, pi)), None until a fix with a heading arrived."""
        return None if self._h is None else float(self._h[0])

    @property
    def heading_rate(self) -> float | None:
        """Rate of the heading (rad/s), None until a fix with a heading arrived."""
        return None if self._h is None else float(self._h[1])

    @property
    def covariance(self) -> np.ndarray:
        """6x6 covariance of [px, py, pz, vx, vy, vz] (m^2, m^2/s, m^2/s^2)."""
        self._require_initialised()
        return self._p.copy()

    @property
    def time(self) -> float | None:
        """Time (s) the estimate refers to (None before the first fix)."""
        return self._t

    @property
    def last_fix_time(self) -> float | None:
        """Time (s) of the last fix that was used (accepted or re-initialised on)."""
        return self._last_fix_time

    def predict(self, t: float) -> None:
        """Propagate the estimate to time t (s); a time not after the filter's is a no-op."""
        if self._t is None or t <= self._t:
            return
        no_fix = self._x[:3]  # any finite fix: only the prediction is kept
        hs = self.config.heading_sigma_rad
        predicted = self._fusion(t - self._t, no_fix, np.ones(3), None, hs)[0]
        self._take(predicted, t)

    def update(
        self, fix: PositionFix, sigma: float | np.ndarray, heading_sigma: float | None = None
    ) -> bool:
        """Fuse one fix at its measurement time fix.t (position noise `sigma`, m, for every
        axis or per axis (3,); heading noise in rad, default from the config). A fix
        measured before the filter's time (a late acoustic fix) is fused where it belongs:
        the filter returns to its state before the first later fix, fuses it, then fuses
        the later fixes again (counted once, when they first arrived). Returns True if the
        fix was used."""
        sigma = _per_axis(sigma)
        if self._t is not None and math.isfinite(fix.t) and fix.t < self._t:
            return self._fuse_late(fix, sigma, heading_sigma)
        return self._fuse(fix, sigma, heading_sigma, count=True)

    def _fuse_late(self, fix: PositionFix, sigma: np.ndarray, heading_sigma: float | None) -> bool:
        history = self._history
        first = next((k for k, entry in enumerate(history) if entry[0].t > fix.t), len(history))
        if first == len(history) and history:
            first -= 1  # the filter was predicted past the fix: fuse the last fix again too
        base = history[first][3] if history else None
        if base is None or (base[0] is not None and fix.t < base[0]):
            self.n_too_old += 1  # measured before anything kept: nothing to return to
            return False
        replay = history[first:]
        del history[first:]
        self._restore(base)
        self.n_late += 1
        used = self._fuse(fix, sigma, heading_sigma, count=True)
        for later, later_sigma, later_heading_sigma, _ in replay:
            self._fuse(later, later_sigma, later_heading_sigma, count=False)
        return used

    def _snapshot(self) -> tuple:
        return (
            self._t, self._x.copy(), self._p.copy(), None if self._h is None else self._h.copy(),
            self._ph.copy(), self._last_fix_time, self._consecutive_rejected,
        )  # fmt: skip

    def _restore(self, snapshot: tuple) -> None:
        (self._t, x, p, h, ph, self._last_fix_time, self._consecutive_rejected) = snapshot
        self._x, self._p, self._ph = x.copy(), p.copy(), ph.copy()
        self._h = None if h is None else h.copy()

    def _remember(
        self, fix: PositionFix, sigma: np.ndarray, hs: float | None, before: tuple
    ) -> None:
        self._history.append((fix, sigma, hs, before))
        horizon = fix.t - self.config.history_s
        while len(self._history) > 1 and self._history[1][0].t < horizon:
            del self._history[0]

    def _fuse(
        self, fix: PositionFix, sigma: np.ndarray, heading_sigma: float | None, count: bool
    ) -> bool:
        before = self._snapshot()
        used = self._fuse_now(fix, sigma, heading_sigma, count)
        if self._t is not None:
            self._remember(fix, sigma, heading_sigma, before)
        return used

    def _fuse_now(
        self, fix: PositionFix, sigma: np.ndarray, heading_sigma: float | None, count: bool
    ) -> bool:
        """The fix at its time (not before the filter's): predict, gate, update."""
        cfg = self.config
        if not _valid(fix, sigma, heading_sigma):
            self.n_invalid += count
            return False
        if fix.source is FixSource.OPTICAL and fix.confidence < cfg.min_confidence:
            self.n_low_confidence += count
            return False
        hs = cfg.heading_sigma_rad if heading_sigma is None else heading_sigma
        z = np.asarray(fix.position_m, dtype=float)
        if self._t is None:
            self._restart(fix, z, sigma, hs)
            self.n_accepted += count
            return True
        dt = max(0.0, fix.t - self._t)
        predicted, (d2, yh, sh), updated = self._fusion(dt, z, sigma, fix.heading_rad, hs)
        self._take(predicted, max(self._t, fix.t))
        use_heading = fix.heading_rad is not None and self._h is not None
        if use_heading:
            d2 += yh**2 / sh
        if cfg.gating and d2 > cfg.gate_sigma**2:
            starved = self._last_fix_time is not None and (
                fix.t - self._last_fix_time > cfg.reacquire_after_s
            )
            if self._consecutive_rejected >= cfg.reacquire_after or starved:
                self._restart(fix, z, sigma, hs)
                self.n_reacquired += count
                return True
            self._consecutive_rejected += 1
            self.n_rejected += count
            return False
        if count:
            self._nis.append((float(d2), 4 if use_heading else 3))
        self._take(updated, self._t, heading=use_heading)
        if not use_heading and fix.heading_rad is not None:
            self._start_heading(fix.heading_rad, hs)
        self._consecutive_rejected = 0
        self._last_fix_time = fix.t
        self.n_accepted += count
        return True

    def _fusion(
        self, dt: float, z: np.ndarray, sigma: np.ndarray, heading: float | None, hs: float
    ) -> tuple[np.ndarray, list[float], np.ndarray]:
        """(predicted, [d2, heading innovation, its variance], updated) of a fix `dt` s
        after the filter's time (`_fusion_function`; packed x, P, h, Ph)."""
        call = self._kernel
        if call is None:
            call = self._kernel = BufferedCall(_fusion_function())
        args = call.inputs
        args[0:6], args[6:42] = self._x, self._p.ravel(order="F")
        if self._h is not None:
            args[42:44], args[44:48] = self._h, self._ph.ravel(order="F")
        args[48], args[49:52], args[52:55] = dt, z, sigma
        args[55] = 0.0 if heading is None else heading
        args[56], args[57], args[58] = (
            hs,
            self.config.process_noise_acc,
            self.config.heading_process_noise_acc,
        )
        out = call.run()
        return out["predicted"].copy(), out["gate"].tolist(), out["updated"].copy()

    def _take(self, packed: np.ndarray, t: float, heading: bool = True) -> None:
        """Set the state from a packed kernel output at time t (the heading filter's only
        if it runs and `heading`)."""
        self._x, self._p = packed[0:6], packed[6:42].reshape(6, 6, order="F")
        if self._h is not None and heading:
            self._h, self._ph = packed[42:44], packed[44:48].reshape(2, 2, order="F")
        self._t = t

    def _restart(self, fix: PositionFix, z: np.ndarray, sigma: np.ndarray, hs: float) -> None:
        """(Re)start on one fix, at rest: a velocity learned before a jump is not evidence
        after it (kept, it turned the jump into a runaway ship)."""
        self._t = fix.t if self._t is None else max(self._t, fix.t)
        self._x = np.concatenate([z, np.zeros(3)])
        vel_var = self.config.init_vel_sigma_m_s**2
        self._p = np.diag(np.concatenate([sigma**2, np.full(3, vel_var)]))
        if fix.heading_rad is not None:
            self._start_heading(fix.heading_rad, hs)
        self._consecutive_rejected = 0
        self._last_fix_time = fix.t

    def _start_heading(self, heading: float, hs: float) -> None:
        self._h = np.array([wrap_angle(heading), 0.0])
        self._ph = np.diag([hs**2, self.config.init_heading_rate_sigma_rad_s**2])

    def consistency(self) -> dict[str, float | int | None]:
        """NIS of the accepted fixes: their count, the mean NIS per degree of freedom (1 for a
        consistent filter) and the share above the 95 % chi-square bound (0.05 expected)."""
        if not self._nis:
            return {"fixes": 0, "nis_per_dof_mean": None, "nis_above_95": None}
        nis = np.array([d2 for d2, _ in self._nis])
        dof = np.array([k for _, k in self._nis])
        bound = np.where(dof == 4, CHI2_95[4], CHI2_95[3])
        return {
            "fixes": len(nis),
            "nis_per_dof_mean": float(np.mean(nis / dof)),
            "nis_above_95": float(np.mean(nis > bound)),
        }

    def _require_initialised(self) -> None:
        if self._t is None:
            raise RuntimeError("the estimator has no fix yet; check `initialised` first")


def _per_axis(sigma: float | np.ndarray) -> np.ndarray:
    """A position noise (m) per axis (3,): a scalar for every axis; a wrong shape gives NaN
    (an invalid fix)."""
    sigma = np.asarray(sigma, dtype=float)
    if sigma.ndim == 0:
        return np.full(3, float(sigma))
    return sigma.copy() if sigma.shape == (3,) else np.full(3, math.nan)


def _valid(fix: PositionFix, sigma: np.ndarray, heading_sigma: float | None) -> bool:
    """A usable fix: finite time, position within MAX_POSITION_M, finite heading if any,
    confidence in [0, 1], and positive finite noise levels."""
    position = np.asarray(fix.position_m, dtype=float)
    finite = (
        math.isfinite(fix.t)
        and position.shape == (3,)
        and bool((np.abs(position) <= MAX_POSITION_M).all())
        and (fix.heading_rad is None or math.isfinite(fix.heading_rad))
        and 0.0 <= fix.confidence <= 1.0
    )
    noise = bool(np.isfinite(sigma).all() and (sigma > 0).all())
    if heading_sigma is not None:
        noise = noise and math.isfinite(heading_sigma) and heading_sigma > 0
    return finite and noise
