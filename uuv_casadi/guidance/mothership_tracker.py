"""The mother ship as the UUV believes it: tracked in the earth frame from relative fixes.

Fixes are relative positions (mother-ship point minus UUV). The tracker maps each into the
earth frame with the UUV's own navigation and filters it with a constant-velocity model,
which the mother ship obeys far better than the relative position does while the UUV
manoeuvres. Its heading comes from optical fixes and, assumed here, from the acoustic link
(each USBL fix carries the mother ship's reported heading).
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections import deque
from typing import Any

import numpy as np

from uuv_casadi.frames import wrap_angle
from uuv_casadi.guidance.pose_filter import EstimatorConfig, PoseFilter
from uuv_casadi.guidance.sensors import RelativeFix
from uuv_casadi.model.layout import ETA

USBL_HEADING_SIGMA_RAD = math.radians(1.0)  # assumed: reported heading over the acoustic link
OPTICAL_FRESH_S = 0.5  # an optical fix older than this counts as "no optical guidance"


class MothershipTracker:
    """Earth-frame estimate of the mother ship: position [m], velocity [m/s], heading
    [rad] and heading rate [rad/s]; the last optical fix's time and confidence."""

    def __init__(self, config: EstimatorConfig) -> None:
        self.filter = PoseFilter(config)
        self.last_optical_t = -math.inf
        self.last_optical_confidence = 0.0
        self.n_skipped = 0
        self.n_delivered = 0  # fixes handed to `fuse_usbl` / `fuse_optical`
        self.n_used = 0  # of them, the ones the estimate took (accepted or restarted on)
        self._keep_s = config.history_s
        self._navigation: deque[tuple[float, np.ndarray]] = deque()  # (t, own eta)

    def record_navigation(self, t: float, own_eta: np.ndarray) -> None:
        """Own navigation eta at t [s]: a late fix maps into the earth frame with the pose
        the vehicle had when the fix was measured, not the one it has when it arrives."""
        self._navigation.append((t, own_eta))
        while len(self._navigation) > 2 and self._navigation[1][0] < t - self._keep_s:
            self._navigation.popleft()

    def navigation_at(self, t: float, fallback: np.ndarray) -> np.ndarray:
        """Own eta at t [s], interpolated in the recorded history (heading across the wrap);
        before it the oldest (the USBL clamps its geometry there too: a fix measured before
        the first tick), after it or without one `fallback` (the latest)."""
        kept = self._navigation
        if len(kept) < 2 or t > kept[-1][0]:
            return fallback
        if t < kept[0][0]:
            return kept[0][1]
        k = bisect.bisect_left(kept, t, key=lambda entry: entry[0])
        (t1, eta1) = kept[k]
        if t1 == t or k == 0:
            return eta1
        (t0, eta0) = kept[k - 1]
        w = (t - t0) / (t1 - t0)
        eta = eta0 + w * (eta1 - eta0)
        psi = ETA["psi"]
        eta[psi] = wrap_angle(eta0[psi] + w * wrap_angle(eta1[psi] - eta0[psi]))
        return eta

    @property
    def initialised(self) -> bool:
        return self.filter.initialised

    def predict(self, t: float) -> None:
        """Propagate the estimate to time t [s]."""
        self.filter.predict(t)

    def fuse_usbl(
        self,
        fix: RelativeFix,
        sensor_sigma_m: float | np.ndarray,
        own_eta: np.ndarray,
        reported_heading: float,
        navigation_sigma_m: np.ndarray | None = None,
    ) -> bool:
        """Fuse a USBL fix at its measurement time, with own navigation of that time; the
        mother ship's heading [rad, earth] is the fix's (reported with it) or, if it has
        none, `reported_heading`. sensor_sigma_m: the fix's 1-sigma noise [m] (every axis,
        or per axis), as the sensor states it (`UsblSensor.sigma_m`); navigation_sigma_m:
        own navigation's position noise [x, y, z] (m), added to the fix's when the config
        says so (`fix_sigma`)."""
        return self._counted(self._fuse_usbl(fix, sensor_sigma_m, own_eta, reported_heading,
                                             navigation_sigma_m))  # fmt: skip

    def _fuse_usbl(
        self,
        fix: RelativeFix,
        sensor_sigma_m: float | np.ndarray,
        own_eta: np.ndarray,
        reported_heading: float,
        navigation_sigma_m: np.ndarray | None,
    ) -> bool:
        own_eta = self.navigation_at(fix.time_measured, own_eta)
        if not self._navigation_ok(own_eta):
            return False
        heading = reported_heading if fix.ship_heading is None else fix.ship_heading
        relative = wrap_angle(heading - own_eta[ETA["psi"]])
        fix = dataclasses.replace(fix, rel_heading=relative)
        sigma = self.fix_sigma(sensor_sigma_m, navigation_sigma_m)
        return self.filter.update(fix.in_earth_frame(own_eta), sigma, USBL_HEADING_SIGMA_RAD)

    def fuse_optical(
        self,
        fix: RelativeFix,
        sensor_sigma_m: float | np.ndarray,
        own_eta: np.ndarray,
        navigation_sigma_m: np.ndarray | None = None,
    ) -> bool:
        """Fuse a camera fix (the sigmas as for `fuse_usbl`); once the estimator
        accepts it, it counts as optical guidance (time, confidence): a camera the gate
        disagrees with guides nothing."""
        if not self._navigation_ok(own_eta):
            return self._counted(False)
        sigma = self.fix_sigma(sensor_sigma_m, navigation_sigma_m)
        used = self.filter.update(fix.in_earth_frame(own_eta), sigma)
        if used:
            self.last_optical_t = fix.t
            self.last_optical_confidence = fix.confidence
        return self._counted(used)

    def _counted(self, used: bool) -> bool:
        self.n_delivered += 1
        self.n_used += bool(used)
        return used

    def fix_sigma(
        self, sensor_sigma_m: float | np.ndarray, navigation_sigma_m: np.ndarray | None
    ) -> float | np.ndarray:
        """The noise of an earth-frame fix (m): the sensor's (every axis) and, with
        `navigation_in_fix_noise`, own navigation's position noise per axis in quadrature
        (the relative fix plus the navigated position); the sensor's alone otherwise."""
        if not self.filter.config.navigation_in_fix_noise or navigation_sigma_m is None:
            return sensor_sigma_m
        return np.hypot(sensor_sigma_m, np.asarray(navigation_sigma_m, dtype=float))

    def _navigation_ok(self, own_eta: np.ndarray) -> bool:
        """A relative fix maps into the earth frame only with finite own navigation."""
        if np.isfinite(own_eta).all():
            return True
        self.n_skipped += 1
        return False

    def optical_confidence(self, t: float) -> float:
        """The last accepted camera fix's confidence while it is fresh (0 without optical
        guidance): the mission's phase switch acts on what the estimator accepted."""
        return self.last_optical_confidence if t - self.last_optical_t <= OPTICAL_FRESH_S else 0.0

    def time_since_fix(self, t: float) -> float:
        """Seconds since the last fix the filter used (t itself if none yet)."""
        last = self.filter.last_fix_time
        return float(t - last) if last is not None else float(t)

    def vertical_speed(self) -> float:
        """The mother ship's depth rate [m/s, positive descending]."""
        return float(self.filter.velocity[2])

    def vertical_speed_sigma(self) -> float:
        """Standard deviation of `vertical_speed` [m/s] (the filter's covariance)."""
        return math.sqrt(max(0.0, float(self.filter.covariance[5, 5])))

    def poses_at(self, t_now: float, times: np.ndarray, fallback_psi: float) -> np.ndarray:
        """Predicted poses eta (N x 6) at `times` [s] (constant velocity and heading rate,
        from the estimate's own time: the filter need not be predicted to `t_now` first);
        `fallback_psi` [rad] until a heading has been fixed."""
        f = self.filter
        tau = times - (t_now if f.time is None else f.time)  # extrapolated from its own time
        out = np.zeros((len(times), ETA.size))
        out[:, ETA.position] = f.position[None, :] + tau[:, None] * f.velocity[None, :]
        heading = f.heading
        if heading is None:
            out[:, ETA["psi"]] = fallback_psi
        else:
            out[:, ETA["psi"]] = heading + tau * (f.heading_rate or 0.0)
        return out

    def pose_at(self, t: float, fallback_psi: float) -> np.ndarray:
        """The predicted pose eta (6,) at one time t [s] (`poses_at` for one time)."""
        f = self.filter
        tau = t - f.time
        out = np.zeros(ETA.size)
        out[ETA.position] = f.position + tau * f.velocity
        heading = f.heading
        out[ETA["psi"]] = (
            fallback_psi if heading is None else heading + tau * (f.heading_rate or 0.0)
        )
        return out

    def counts(self) -> dict[str, Any]:
        """Fixes delivered and used; "rejected": delivered and not used, for any reason
        (one count of one definition: the log's ``*/fix_rejected`` messages and fixes.csv's
        ``used = False`` rows, docs/fieldlog.md#counts), and its reasons: failed the gate
        ("gated"), camera fixes below the confidence threshold ("low_confidence"), invalid
        fixes (non-finite or absurd), fixes skipped because own navigation was not finite,
        fixes older than the history ("too_old"). Then fixes accepted, re-initialisations,
        fixes fused late (at their measurement time), and the filter's consistency
        (`PoseFilter.consistency`: NIS of the accepted fixes)."""
        f = self.filter
        return {
            "delivered": self.n_delivered,
            "used": self.n_used,
            "rejected": self.n_delivered - self.n_used,
            "gated": f.n_rejected,
            "low_confidence": f.n_low_confidence,
            "accepted": f.n_accepted,
            "reacquired": f.n_reacquired,
            "invalid": f.n_invalid,
            "skipped_no_navigation": self.n_skipped,
            "fused_late": f.n_late,
            "too_old": f.n_too_old,
            "consistency": f.consistency(),
        }
