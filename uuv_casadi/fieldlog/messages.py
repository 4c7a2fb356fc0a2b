"""ROS 2 messages as the plain dicts `mcap-ros2-support` encodes, from the toolkit's values
(SI, rad, NED), and back. One function per message shape; `stamp` and `seconds` convert
between float seconds and a ROS 2 time (whole nanoseconds)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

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
