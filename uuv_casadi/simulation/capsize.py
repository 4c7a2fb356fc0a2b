"""The capsize watch: the plant's true roll and pitch against the mission's attitude limit.

A vehicle whose |roll| or |pitch| passes `MissionConfig.attitude_limit_deg` has capsized
(or pitched over): its thrusters no longer act where the controller's model says and no
docking strategy applies, so the run ends there as `capsized` instead of flying on into a
timeout. The watch reads the states the plant returns on the sensor grid; it changes
nothing, so a run that stays within the limit is the same run bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uuv_casadi.frames import wrap_angle
from uuv_casadi.model.layout import StateLayout

_AXES = (("phi", "roll"), ("theta", "pitch"))


@dataclass(frozen=True)
class Capsize:
    """The first sample past the limit: its time [s], which rotation, its angle (signed,
    roll wrapped to [-180, 180)) and the limit [deg]."""

    t: float
    axis: str
    angle_deg: float
    limit_deg: float

    def event(self) -> dict[str, Any]:
        """The run's events.json entry."""
        return {
            "t": self.t, "kind": "capsized", "axis": self.axis,
            "angle_deg": self.angle_deg, "limit_deg": self.limit_deg,
        }  # fmt: skip


class AttitudeWatch:
    """Finds the first state of a plant's states past |angle| > `limit_deg` [deg]."""

    def __init__(self, layout: StateLayout, limit_deg: float) -> None:
        self._rows = layout.index(tuple(name for name, _ in _AXES))
        self.limit_deg = float(limit_deg)
        self._limit = math.radians(limit_deg)

    def first(self, times: np.ndarray, states: np.ndarray) -> Capsize | None:
        """The first column of `states` (n_x x N, at `times` [s]) with |roll| or |pitch|
        beyond the limit, None if there is none (non-finite angles are not a capsize: the
        loop calls that `diverged`)."""
        angles = np.asarray(wrap_angle(states[self._rows].reshape(2, -1)))
        beyond = np.abs(angles) > self._limit
        columns = np.flatnonzero(beyond.any(axis=0))
        if columns.size == 0:
            return None
        k = int(columns[0])
        row = int(np.argmax(np.abs(angles[:, k])))
        angle = math.degrees(float(angles[row, k]))
        return Capsize(float(np.asarray(times)[k]), _AXES[row][1], angle, self.limit_deg)
