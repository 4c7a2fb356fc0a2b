"""The samples an identification needs, read from a log into arrays.

Everything comes through the replay's bounded reader and topic map
(`fieldlog.reader.read_inputs`), so a bag laid out otherwise is read the same way and a
damaged log is refused as the replay refuses it: navigation (pose and body velocity), the
thrust each unit delivered [N] from a Float64MultiArray topic (the toolkit's
``/uuv/thrusters``) and the current estimate [m/s, NED] from the replay's ``current`` input
(still water when the log has none). `samples_from` makes the same samples from arrays.

The current estimate is averaged over `CURRENT_WINDOW_S` (a current changes over minutes;
the DVL's measurement noise is white at the control rate, and in the relative velocity it
would be an error in the regressors). Each DOF's velocity noise is the rms of the raw
velocity about its smoothing (`Samples.nu_sigma`, never below `SIGMA_FLOOR`).

Accelerations nu_dot [m/s^2, rad/s^2] are the derivative of a Savitzky-Golay smoothing
polynomial fitted to the navigation velocities (`scipy.signal.savgol_filter`), on the
navigation's own uniform grid; the equation is then evaluated at each thrust sample, with
the navigation interpolated there, because the thrust is what is known only at its instants.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog.reader import read_inputs
from uuv_casadi.fieldlog.topics import TopicMap

#: The toolkit's topic of the thrust each unit delivers [N] (docs/fieldlog.md).
THRUST_TOPIC = "/uuv/thrusters"
#: The current estimate's averaging window [s] (centred).
CURRENT_WINDOW_S = 60.0
#: Floor of a DOF's velocity noise [m/s, rad/s] (a noise-free log: the simulation's rounding).
SIGMA_FLOOR = 1e-5


@dataclass(frozen=True)
class Samples:
    """One row per thrust sample: t [s], nu [m/s, rad/s] (N x 6, smoothed), nu_dot (N x 6),
    eta [m, rad] (N x 6), thrust per unit [N] (N x n), current [m/s, NED] (N x 3); nu_raw:
    the navigation's velocities as measured (N x 6, None: only `nu` is known) and nu_sigma
    the noise of [nu; phi, theta, psi] (9) [m/s, rad/s, rad] (the output-error fit's weights)."""

    t: np.ndarray
    nu: np.ndarray
    nu_dot: np.ndarray
    eta: np.ndarray
    thrust: np.ndarray
    current: np.ndarray
    labels: tuple[str, ...]
    nu_raw: np.ndarray | None = None
    nu_sigma: tuple[float, ...] | None = None  # 9 values

    def part(self, rows: slice) -> Samples:
        raw = None if self.nu_raw is None else self.nu_raw[rows]
        return Samples(
            self.t[rows], self.nu[rows], self.nu_dot[rows], self.eta[rows],
            self.thrust[rows], self.current[rows], self.labels, raw, self.nu_sigma,
        )  # fmt: skip


def read_samples(
    path: Path | str,
    n_thrusters: int,
    topic_map: TopicMap | None = None,
    thrust_topic: str = THRUST_TOPIC,
    window_s: float = 2.0,
) -> Samples:
    """The log at `path` as `Samples`; `window_s`: the smoothing window [s]. The log is read
    by the replay's bounded reader (`fieldlog.reader.read_inputs`), the thrust topic as its
    Float64MultiArray input (the kind that carries the rpm feedback). Raises `UserError`
    naming what the log lacks."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such log file")
    mapped = dataclasses.replace(topic_map or TopicMap(), rpm_feedback=(thrust_topic,))
    inputs = read_inputs(path, mapped)
    if not inputs.rpm_feedback:
        raise UserError(
            f"{path}: no thrust per unit on topic {thrust_topic} (--thrust-topic names it)"
        )
    origin = min(inputs.rpm_feedback)  # [ns]: seconds from here keep float's resolution
    t_thr = _seconds(sorted(inputs.rpm_feedback), origin)
    values = [inputs.rpm_feedback[ns] for ns in sorted(inputs.rpm_feedback)]
    if len({v.size for v in values}) != 1:
        raise UserError(f"{path}: {thrust_topic}: messages of different sizes")
    thrust = np.vstack(values)
    if thrust.shape[1] != n_thrusters:
        raise UserError(
            f"{path}: {thrust_topic} has {thrust.shape[1]} values a message; "
            f"the vehicle has {n_thrusters} thrusters"
        )
    t_nav = _seconds([ns for ns, _ in inputs.navigation], origin)
    nav = np.vstack([value for _, value in inputs.navigation])
    current = None
    if inputs.current:
        t_cur = _seconds([ns for ns, _ in inputs.current], origin)
        current = (t_cur, np.vstack([v for _, v in inputs.current]))
    return samples_from(t_nav, nav, t_thr, thrust, current, window_s, str(path))


def _seconds(stamps_ns, origin_ns: int) -> np.ndarray:
    """Stamps [ns] as seconds after `origin_ns`, subtracted in integers first: a stamp of
    a real epoch (1.8e18 ns) as float seconds has a resolution of 2.4e-7 s, coarser than
    the uniform-grid check allows."""
    return (np.asarray(stamps_ns, dtype=np.int64) - np.int64(origin_ns)) * 1e-9


def samples_from(
    t_nav: np.ndarray,
    nav: np.ndarray,
    t_thrust: np.ndarray,
    thrust: np.ndarray,
    current: tuple[np.ndarray, np.ndarray] | None = None,
    window_s: float = 2.0,
    source: str = "the log",
) -> Samples:
    """`Samples` from arrays: the navigation [eta; nu] (N x 12) at t_nav [s] (a uniform
    grid), the thrust per unit [N] at t_thrust [s], the current estimate (times [s], NED
    [m/s]) or None (still water). Raises `UserError` (naming `source`) when they do not
    make samples."""
    t_nav, first = np.unique(np.asarray(t_nav, dtype=float), return_index=True)
    nav = np.asarray(nav, dtype=float)[first]
    eta, nu = nav[:, :6], nav[:, 6:12]
    if not np.isfinite(nu).all():
        raise UserError(f"{source}: the navigation has no velocities (Odometry twist needed)")
    dt = np.diff(t_nav)
    if t_nav.size < 20 or np.ptp(dt) > 1e-6 * max(dt.mean(), 1e-9):
        raise UserError(f"{source}: the navigation is not on a uniform grid of >= 20 samples")
    h = float(dt.mean())
    window = max(5, round(window_s / h) | 1)
    if window >= t_nav.size:
        raise UserError(f"{source}: the navigation spans less than the {window_s:g} s window")
    nu_smooth = savgol_filter(nu, window, 3, axis=0)
    nu_dot = savgol_filter(nu, window, 3, deriv=1, delta=h, axis=0)
    edge = (window // 2) * h  # the filter's ends are extrapolated: left out
    keep = (t_thrust >= t_nav[0] + edge) & (t_thrust <= t_nav[-1] - edge)
    t = t_thrust[keep]
    if t.size < 10:
        raise UserError(f"{source}: fewer than 10 thrust samples overlap the navigation")

    def at(values: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(t, t_nav, values[:, j]) for j in range(values.shape[1])])

    attitude = np.unwrap(eta[:, 3:6], axis=0)
    pose = at(np.column_stack([eta[:, :3], attitude]))
    if current is not None:
        current_at = _moving_average(*current, t, CURRENT_WINDOW_S)
    else:
        current_at = np.zeros((t.size, 3))
    smooth = np.hstack([nu_smooth, savgol_filter(attitude, window, 3, axis=0)])
    raw = np.hstack([nu, attitude])
    sigma = np.maximum(np.sqrt(np.mean((raw - smooth) ** 2, axis=0)), SIGMA_FLOOR)
    return Samples(
        t, at(nu_smooth), at(nu_dot), pose, np.asarray(thrust)[keep], current_at, (),
        at(nu), tuple(float(v) for v in sigma),
    )  # fmt: skip


def _moving_average(times: np.ndarray, values: np.ndarray, at: np.ndarray, window_s: float):
    """The mean of `values` (rows at `times`) over the window of `window_s` centred on each
    of `at` (cut at the log's ends)."""
    sums = np.vstack([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    lo = np.searchsorted(times, at - window_s / 2, side="left")
    hi = np.maximum(np.searchsorted(times, at + window_s / 2, side="right"), lo + 1)
    hi = np.minimum(hi, times.size)
    lo = np.minimum(lo, hi - 1)
    return (sums[hi] - sums[lo]) / (hi - lo)[:, None]
