"""The samples an identification needs, read from a log into arrays.

Navigation (pose and body velocity) comes through the replay's reader and topic map
(`fieldlog.reader.read_inputs`), so a bag laid out otherwise is read the same way; the
thrust each unit delivered [N] from a Float64MultiArray topic (the toolkit's
``/uuv/thrusters``); the current estimate [m/s, NED] from the replay's ``current`` input
(held from its last value; still water when the log has none).

Accelerations nu_dot [m/s^2, rad/s^2] are the derivative of a Savitzky-Golay smoothing
polynomial fitted to the navigation velocities (`scipy.signal.savgol_filter`), on the
navigation's own uniform grid; the equation is then evaluated at each thrust sample, with
the navigation interpolated there, because the thrust is what is known only at its instants.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog.reader import read_inputs
from uuv_casadi.fieldlog.topics import TopicMap

#: The toolkit's topic of the thrust each unit delivers [N] (docs/fieldlog.md).
THRUST_TOPIC = "/uuv/thrusters"


@dataclass(frozen=True)
class Samples:
    """One row per thrust sample: t [s], nu [m/s, rad/s] (N x 6), nu_dot (N x 6), eta [m, rad]
    (N x 6), thrust per unit [N] (N x n), current [m/s, NED] (N x 3)."""

    t: np.ndarray
    nu: np.ndarray
    nu_dot: np.ndarray
    eta: np.ndarray
    thrust: np.ndarray
    current: np.ndarray
    labels: tuple[str, ...]

    def part(self, rows: slice) -> Samples:
        return Samples(
            self.t[rows], self.nu[rows], self.nu_dot[rows], self.eta[rows],
            self.thrust[rows], self.current[rows], self.labels,
        )  # fmt: skip


def _thrust_messages(path: Path, topic: str) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    times, values, labels = [], [], ()
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, message, decoded in reader.iter_decoded_messages(topics=[topic]):
            times.append(message.log_time * 1e-9)
            values.append(np.asarray(decoded.data, dtype=float))
            if decoded.layout.dim:
                labels = tuple(decoded.layout.dim[0].label.split(","))
    if not times:
        raise UserError(f"{path}: no thrust per unit on topic {topic} (--thrust-topic names it)")
    if len({v.size for v in values}) != 1:
        raise UserError(f"{path}: {topic}: messages of different sizes")
    return np.array(times), np.vstack(values), labels


def read_samples(
    path: Path | str,
    n_thrusters: int,
    topic_map: TopicMap | None = None,
    thrust_topic: str = THRUST_TOPIC,
    window_s: float = 2.0,
) -> Samples:
    """The log at `path` as `Samples`; `window_s`: the smoothing window [s]. Raises
    `UserError` naming what the log lacks."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such log file")
    inputs = read_inputs(path, topic_map)
    t_nav = np.array([ns for ns, _ in inputs.navigation], dtype=float) * 1e-9
    nav = np.vstack([value for _, value in inputs.navigation])
    t_nav, first = np.unique(t_nav, return_index=True)
    nav = nav[first]
    eta, nu = nav[:, :6], nav[:, 6:12]
    if not np.isfinite(nu).all():
        raise UserError(f"{path}: the navigation has no velocities (Odometry twist needed)")
    dt = np.diff(t_nav)
    if t_nav.size < 20 or np.ptp(dt) > 1e-6 * max(dt.mean(), 1e-9):
        raise UserError(f"{path}: the navigation is not on a uniform grid of >= 20 samples")
    h = float(dt.mean())
    window = max(5, round(window_s / h) | 1)
    if window >= t_nav.size:
        raise UserError(f"{path}: the navigation spans less than the {window_s:g} s window")
    nu_smooth = savgol_filter(nu, window, 3, axis=0)
    nu_dot = savgol_filter(nu, window, 3, deriv=1, delta=h, axis=0)
    t_thr, thrust, labels = _thrust_messages(path, thrust_topic)
    if thrust.shape[1] != n_thrusters:
        raise UserError(
            f"{path}: {thrust_topic} has {thrust.shape[1]} values a message; "
            f"the vehicle has {n_thrusters} thrusters"
        )
    edge = (window // 2) * h  # the filter's ends are extrapolated: left out
    keep = (t_thr >= t_nav[0] + edge) & (t_thr <= t_nav[-1] - edge)
    t = t_thr[keep]
    if t.size < 10:
        raise UserError(f"{path}: fewer than 10 thrust samples overlap the navigation")

    def at(values: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(t, t_nav, values[:, j]) for j in range(values.shape[1])])

    angles = np.unwrap(eta[:, 3:6], axis=0)
    pose = at(np.column_stack([eta[:, :3], angles]))
    if inputs.current:
        t_cur = np.array([ns for ns, _ in inputs.current], dtype=float) * 1e-9
        cur = np.vstack([v for _, v in inputs.current])
        index = np.clip(np.searchsorted(t_cur, t, side="right") - 1, 0, len(t_cur) - 1)
        current = cur[index]
    else:
        current = np.zeros((t.size, 3))
    return Samples(t, at(nu_smooth), at(nu_dot), pose, thrust[keep], current, labels)
