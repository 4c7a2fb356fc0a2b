"""ROS 2 messages as the plain dicts `mcap-ros2-support` encodes, from the toolkit's values
(SI, rad, NED), and back. One function per message shape; `stamp` and `seconds` convert
between float seconds and a ROS 2 time (whole nanoseconds); `start_time_ns` reads the
epoch a log's stamps start from (`--start-time`)."""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Sequence
from decimal import Decimal, InvalidOperation

import numpy as np

from uuv_casadi.errors import UserError
from uuv_casadi.frames import euler_angles, quaternion

_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def nanoseconds(t: float) -> int:
    """t [s] as whole nanoseconds (a ROS 2 time, an MCAP log time)."""
    return round(t * 1e9)


def nanoseconds_of(times) -> np.ndarray:
    """`nanoseconds` of many times [s] at once (the same rounding: half to even), int64."""
    return np.rint(np.asarray(times, dtype=float) * 1e9).astype(np.int64)


def seconds(ns: int) -> float:
    return ns / 1e9


#: A ROS 2 time's seconds are a signed 32-bit integer: the last second a stamp can hold.
LAST_STAMP_S = 2**31 - 1
_START_EXPECTED = (
    "expected an ISO 8601 time with its zone (2026-12-25T09:30:00Z, "
    "2026-12-25T10:30:00.25+01:00) or seconds since 1970-01-01 UTC (1798191000.25)"
)


def start_time_ns(text: str, span_s: float = 0.0, option: str = "--start-time") -> int:
    """The epoch [ns since 1970-01-01 UTC] of `text`: ISO 8601 with a zone (Z or an
    offset; microseconds at most) or seconds since the epoch (a decimal number, read
    exactly to the nanosecond). A log of `span_s` [s] from it must end by `LAST_STAMP_S`
    (a ROS 2 stamp's signed 32-bit seconds). Raises `UserError` (one line) otherwise."""
    text = text.strip()
    last = LAST_STAMP_S - math.ceil(span_s)
    end = dt.datetime.fromtimestamp(last, dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    outside = UserError(
        f"{option}: {text[:40]!r} is outside 1970-01-01T00:00:00Z .. {end} "
        f"(a ROS 2 stamp's 32-bit seconds, less the run's {span_s:g} s)"
    )
    try:
        value = Decimal(text)
    except InvalidOperation:
        try:
            when = dt.datetime.fromisoformat(text)
        except ValueError:
            raise UserError(f"{option}: {_START_EXPECTED}, got {text[:40]!r}") from None
        if when.tzinfo is None:
            raise UserError(
                f"{option}: {text[:40]!r} has no zone; append Z for UTC ({_START_EXPECTED})"
            ) from None
        since = when - dt.datetime(1970, 1, 1, tzinfo=dt.timezone.utc)
        value = Decimal(since.days * 86_400 + since.seconds) + Decimal(since.microseconds) / 10**6
    if not value.is_finite():
        raise UserError(f"{option}: {_START_EXPECTED}, got {text[:40]!r}")
    if not 0 <= value <= last:  # compared before scaling: no huge integer is made
        raise outside
    ns = int((value * 10**9).to_integral_value())
    return ns


def iso_utc(ns: int) -> str:
    """ns since the epoch as ISO 8601 UTC, to the nanosecond (a log's metadata)."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    day = dt.datetime.fromtimestamp(sec, dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    return f"{day}.{nanosec:09d}Z"


def header(ns: int, frame: str) -> dict:
    sec, nanosec = divmod(ns, 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame}


def stamp_ns(message) -> int:
    """A stamped message's header time [ns]."""
    stamp = message.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def vector(v: Sequence[float]) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def orientation(phi: float, theta: float, psi: float) -> dict:
    x, y, z, w = (float(v) for v in quaternion(float(phi), float(theta), float(psi)))
    return {"x": x, "y": y, "z": z, "w": w}


def pose(eta: Sequence[float]) -> dict:
    """A geometry_msgs/Pose of eta = [x, y, z, phi, theta, psi] (m, rad)."""
    return {"position": vector(eta[:3]), "orientation": orientation(*eta[3:6])}


def covariance(diagonal: Sequence[float]) -> list[float]:
    """A 6 x 6 row-major covariance with `diagonal` (NaN entries as 0)."""
    out = [0.0] * 36
    for i, value in enumerate(diagonal):
        out[7 * i] = float(value) if math.isfinite(value) else 0.0
    return out


def odometry(ns: int, frame: str, child: str, eta, nu, pose_variance=None) -> dict:
    """nav_msgs/Odometry: pose eta in `frame`, body velocities nu [u, v, w, p, q, r] in
    `child` (the body)."""
    return {
        "header": header(ns, frame),
        "child_frame_id": child,
        "pose": {"pose": pose(eta), "covariance": covariance(pose_variance or ())},
        "twist": {
            "twist": {"linear": vector(nu[:3]), "angular": vector(nu[3:6])},
            "covariance": [0.0] * 36,
        },
    }


def eta_of(p) -> np.ndarray:
    """eta [x, y, z, phi, theta, psi] (m, rad) of a decoded geometry_msgs/Pose."""
    q = p.orientation
    angles = euler_angles(q.x, q.y, q.z, q.w) if (q.x, q.y, q.z, q.w) != (0, 0, 0, 0) else (0,) * 3
    return np.array([p.position.x, p.position.y, p.position.z, *angles], dtype=float)


def nu_of(twist) -> np.ndarray:
    """[u, v, w, p, q, r] of a decoded geometry_msgs/Twist."""
    a, b = twist.linear, twist.angular
    return np.array([a.x, a.y, a.z, b.x, b.y, b.z], dtype=float)


def transform(ns: int, parent: str, child: str, eta) -> dict:
    rotation = orientation(*eta[3:6]) if len(eta) >= 6 else _IDENTITY
    return {
        "header": header(ns, parent),
        "child_frame_id": child,
        "transform": {"translation": vector(eta[:3]), "rotation": rotation},
    }


def floats(values: Sequence[float], labels: Sequence[str] = ()) -> dict:
    """std_msgs/Float64MultiArray, one dimension labelled by `labels` (joined by ',')."""
    values = [float(v) for v in values]
    label = ",".join(labels)
    dim = [{"label": label, "size": len(values), "stride": len(values)}]
    return {"layout": {"dim": dim, "data_offset": 0}, "data": values}


def marker(ns_time: int, frame: str, name: str, kind: int, eta, scale, rgba, points=()) -> dict:
    """One visualization_msgs/Marker (kind: 1 cube, 2 sphere, 3 cylinder, 4 line strip)."""
    r, g, b, a = rgba
    return {
        "header": header(ns_time, frame), "ns": name, "id": 0, "type": kind, "action": 0,
        "pose": pose(eta), "scale": vector(scale), "color": {"r": r, "g": g, "b": b, "a": a},
        "lifetime": {"sec": 0, "nanosec": 0}, "frame_locked": True,
        "points": [vector(p) for p in points], "colors": [],
    }  # fmt: skip
