"""The controller's reference over the horizon, from the mission's setpoint.

The target is the predicted docking point (`mission.geometry`) plus the setpoint's vertical
offset, with two mission behaviours on top: the depth hold (HOVER holds the depth it had
when the hold began) and the approach governor, which closes the initial gap to the target
at most at `MissionConfig.approach_speed_m_s`, the last metres exponentially, instead of
stepping the reference 7 m away (a step saturated the lateral thrusters).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from uuv_casadi.controller.interface import Reference, StepSpec
from uuv_casadi.guidance.mothership_tracker import MothershipTracker
from uuv_casadi.mission.geometry import depth_limit, docking_reference
from uuv_casadi.mission.state_machine import MissionConfig, Setpoint
from uuv_casadi.model.layout import ETA, POSE, POSITION_NAMES
from uuv_casadi.model.mothership import MothershipParams
from uuv_casadi.model.params import VehicleParams


class HorizonReference:
    """Builds each step's `Reference`; remembers the held depth and the governed gap."""

    def __init__(
        self, vehicle: VehicleParams, mothership: MothershipParams, config: MissionConfig
    ) -> None:
        self.vehicle = vehicle
        self.mothership = mothership
        self.config = config
        self.hold_depth: float | None = None
        self._gap: np.ndarray | None = None  # governed reference minus docking target [m]

    def build(
        self,
        t: float,
        spec: StepSpec,
        setpoint: Setpoint,
        own_eta: np.ndarray,
        tracker: MothershipTracker,
    ) -> tuple[Reference, np.ndarray | None]:
        """(the reference at t + dt .. t + Np dt, the predicted mother-ship poses (Np x 6)
        or None without guidance). own_eta: the UUV's navigation pose [m, rad]."""
        times = t + _steps(spec.dt, spec.horizon)
        if not np.isfinite(own_eta).all():  # no navigation: no reference, nothing latched
            nan = np.full(len(times), np.nan)
            return Reference(np.tile(nan, (POSE.size, 1)), nan, math.nan), None
        position = own_eta[ETA.position]
        psi = own_eta[ETA["psi"]]
        z_row = POSE["z"]
        if setpoint.hold_depth:
            self.hold_depth = own_eta[ETA["z"]] if self.hold_depth is None else self.hold_depth
        else:
            self.hold_depth = None
        if not tracker.initialised:  # no guidance yet: hold position
            hold = np.zeros(POSE.size)
            hold[POSE.position] = position
            hold[POSE["psi"]] = psi
            pose = np.tile(hold[:, None], (1, len(times)))
            return Reference.around(pose, np.full(len(times), np.inf), psi), None
        ms_pred = tracker.poses_at(t, times, psi)
        offset = setpoint.vertical_offset_m or 0.0
        pose = docking_reference(ms_pred, self.mothership, self.vehicle, offset).T
        if self.hold_depth is not None:
            pose[z_row, :] = self.hold_depth
        speed = self.config.approach_speed_m_s
        if speed is not None:
            if self._gap is None:
                now = tracker.poses_at(t, np.array([t]), psi)
                target = docking_reference(now, self.mothership, self.vehicle, offset)[0]
                self._gap = position - target[POSE.position]
            tc = self.config.approach_time_constant_s
            offsets = governed_gap(self._gap, speed, times - t, tc)
            pose[POSE.position] += offsets
            self._gap = offsets[:, 0].copy()  # the gap one period on: the next step's
        limit = depth_limit(ms_pred, self.mothership, self.vehicle)
        return Reference.around(pose, limit, psi), ms_pred


@functools.lru_cache(maxsize=16)
def _steps(dt: float, horizon: int) -> np.ndarray:
    """dt, 2 dt, .., horizon dt [s] (read-only: shared by every step of a phase)."""
    steps = dt * np.arange(1, horizon + 1)
    steps.flags.writeable = False
    return steps


def governed_gap(
    gap: np.ndarray, speed: float, tau: np.ndarray, time_constant: float
) -> np.ndarray:
    """The reference's remaining offset from the target after tau [s] (3 x N).

    The gap shrinks along its own direction at `speed` [m/s] while it is longer than
    speed * time_constant, then decays exponentially with `time_constant` [s]: a smooth
    arrival, without the braking transient of a constant-speed reference.
    """
    norm = math.sqrt(float(gap @ gap))
    if norm == 0.0:
        return np.zeros((len(POSITION_NAMES), len(tau)))
    knee = speed * time_constant
    linear_time = max(0.0, (norm - knee) / speed)
    length = np.where(
        tau <= linear_time,
        norm - speed * tau,
        min(norm, knee) * np.exp(-(tau - linear_time) / time_constant),
    )
    return gap[:, None] * (length / norm)[None, :]
