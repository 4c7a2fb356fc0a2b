"""Frames and angles, numerically (numpy): the ground floor every layer may use.

NED earth frame (x north, y east, z down = depth), body frame x forward / y starboard /
z down, zyx Euler angles eta = [x, y, z, phi, theta, psi] (m, rad). The symbolic (CasADi)
versions for the models are `uuv_casadi.model.kinematics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Vector = Sequence[float] | np.ndarray


def wrap_angle(angle):
    """Wrap angles in rad to [-pi, pi) (a float for a scalar, an array for an array)."""
    if isinstance(angle, float):  # Python's float % is numpy's mod: the same bits, faster
        return float((angle + math.pi) % (2.0 * math.pi) - math.pi)
    wrapped = np.mod(np.asarray(angle, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def unwrap_near(angle, near: float):
    """`angle` (rad) shifted by whole turns to lie within pi of `near` (rad), in
    (near - pi, near + pi] (the complex argument's branch, kept for bit-identical runs;
    `wrap_angle` is the [-pi, pi) convention everywhere else)."""
    return near + np.angle(np.exp(1j * (np.asarray(angle) - near)))


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_b^n: body-to-NED rotation for zyx Euler angles in rad (Fossen 2011, eq. 2.18)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def body_point_earth(eta: Vector, offset_body: Vector) -> np.ndarray:
    """Earth-frame position (m) of a point fixed at `offset_body` (m) in the body of pose eta."""
    x, y, z, phi, theta, psi = np.asarray(eta, dtype=float)[:6].tolist()
    a, b, c = np.asarray(offset_body, dtype=float).tolist()
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(  # rotation_matrix(phi, theta, psi) @ offset, written out (3x faster)
        [
            x + (cp * ct * a + (-sp * cf + cp * st * sf) * b + (sp * sf + cp * cf * st) * c),
            y + (sp * ct * a + (cp * cf + sf * st * sp) * b + (-cp * sf + st * sp * cf) * c),
            z + (-st * a + ct * sf * b + ct * cf * c),
        ]
    )


def earth_to_heading_xy(psi: float, dx: float, dy: float) -> tuple[float, float]:
    """An earth-frame horizontal vector (dx north, dy east) in the frame turned by heading
    psi (rad): (forward, starboard)."""
    c, s = math.cos(psi), math.sin(psi)
    return c * dx + s * dy, -s * dx + c * dy


def quaternion(phi, theta, psi):
    """The unit quaternion (x, y, z, w) of zyx Euler angles in rad: the same rotation as
    `rotation_matrix` (Fossen 2011, eq. 2.38, scalar last as ROS orders it). Floats, or
    arrays (one quaternion per element)."""
    if isinstance(phi, float | int) and isinstance(theta, float | int):
        cos, sin, half = math.cos, math.sin, 0.5  # scalars: math's, 10x faster than numpy's
    else:
        cos, sin, half = np.cos, np.sin, 0.5
    cf, sf = cos(phi * half), sin(phi * half)
    ct, st = cos(theta * half), sin(theta * half)
    cp, sp = cos(psi * half), sin(psi * half)
    return (
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
        cf * ct * cp + sf * st * sp,
    )


def euler_angles(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """(phi, theta, psi) [rad] of a quaternion (x, y, z, w, any norm > 0): `quaternion`'s
    inverse, psi in [-pi, pi]."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return phi, theta, psi
