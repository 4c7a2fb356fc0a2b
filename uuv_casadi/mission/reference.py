"""The controller's reference over the horizon, from the mission's setpoint.

The target is the predicted docking point (`mission.geometry`) plus the setpoint's vertical
offset, with two mission behaviours on top: the depth hold (HOVER holds the depth it had
when the hold began) and the approach governor, which closes the initial gap to the target
at most at `MissionConfig.approach_speed_m_s`, the last metres exponentially, instead of
stepping the reference 7 m away (a step saturated the lateral thrusters). A mission that
aborts (`Setpoint.back_off`, after a thruster failure) has its reference moved to a standoff
behind the vehicle instead (`HorizonReference.build`).
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from uuv_casadi.buffered import BufferedCall
from uuv_casadi.controller.interface import NO_DEPTH_LIMIT_M, Reference, StepSpec
from uuv_casadi.guidance.mothership_tracker import MothershipTracker
from uuv_casadi.mission.geometry import docking_reference
from uuv_casadi.mission.state_machine import MissionConfig, Setpoint
from uuv_casadi.model.layout import ETA, POSITION_NAMES
from uuv_casadi.model.mothership import MothershipParams
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import control_layout


class HorizonReference:
    """Builds each step's `Reference` (the rows of the vehicle's `ControlLayout.outputs`,
    roll and pitch level); remembers the held depth and the governed gap."""

    def __init__(
        self, vehicle: VehicleParams, mothership: MothershipParams, config: MissionConfig
    ) -> None:
        self.vehicle = vehicle
        self.outputs = control_layout(vehicle).outputs
        self.mothership = mothership
        self.config = config
        self.hold_depth: float | None = None
        self._gap: np.ndarray | None = None  # governed reference minus docking target [m]
        self._standoff: tuple[float, np.ndarray, np.ndarray, float] | None = None  # ABORT's

    def build(
        self,
        t: float,
        spec: StepSpec,
        setpoint: Setpoint,
        own_eta: np.ndarray,
        tracker: MothershipTracker,
    ) -> tuple[Reference, np.ndarray | None]:
        """(the reference at t + dt .. t + Np dt, the predicted mother-ship pose eta at
        t + dt, or None without guidance). own_eta: the UUV's navigation pose [m, rad].

        With `Setpoint.back_off` (ABORT) the positions and heading are replaced by the
        back-off (`_backed_off`); the depth limit stays the deck's."""
        reference, ship = self._track(t, spec, setpoint, own_eta, tracker)
        if not setpoint.back_off:
            self._standoff = None
        elif np.isfinite(own_eta).all():
            reference = self._backed_off(t, spec, reference, own_eta, tracker)
        return reference, ship

    def _backed_off(
        self,
        t: float,
        spec: StepSpec,
        tracked: Reference,
        own_eta: np.ndarray,
        tracker: MothershipTracker,
    ) -> Reference:
        """The abort's reference: from where the vehicle was when the abort began to a
        standoff `MissionConfig.abort_back_off_m` behind it along the mother ship's
        heading (the estimate's; the vehicle's own without guidance), no deeper than it
        was and at least hover_offset_m above the docking point, at approach_speed_m_s (a
        step without one), on the heading it had; fixed over ground, so a ship under way
        leaves it further behind. Roll and pitch level; `tracked`'s depth limit."""
        cfg, out = self.config, self.outputs
        psi = float(own_eta[ETA["psi"]])
        if self._standoff is None:
            start = np.array(own_eta[ETA.position], dtype=float)
            heading = tracker.filter.heading if tracker.initialised else None
            back = psi if heading is None else float(heading)
            standoff = start - cfg.abort_back_off_m * np.array([math.cos(back), math.sin(back), 0])
            if tracker.initialised:
                dock = docking_reference(tracker.pose_at(t, psi), self.mothership, self.vehicle)
                standoff[2] = min(start[2], float(dock[0][ETA["z"]]) - cfg.hover_offset_m)
            self._standoff = (t, start, standoff, psi)
        t0, start, standoff, psi0 = self._standoff
        times = t + _steps(spec.dt, spec.horizon)
        span = standoff - start
        length = float(np.linalg.norm(span))
        speed = cfg.approach_speed_m_s
        if speed is None or length == 0.0:
            share = np.ones(len(times))
        else:
            share = np.minimum(1.0, speed * (times - t0) / length)
        pose = np.array(tracked.pose, dtype=float)
        pose[out.position] = start[:, None] + span[:, None] * share[None, :]
        pose[out["psi"]] = psi0
        return Reference.around(pose, tracked.depth_limit, psi)

    def _track(
        self,
        t: float,
        spec: StepSpec,
        setpoint: Setpoint,
        own_eta: np.ndarray,
        tracker: MothershipTracker,
    ) -> tuple[Reference, np.ndarray | None]:
        """`build`'s reference without the back-off."""
        times = t + _steps(spec.dt, spec.horizon)
        if not np.isfinite(own_eta).all():  # no navigation: no reference, nothing latched
            nan = np.full(len(times), np.nan)
            return Reference(np.tile(nan, (self.outputs.size, 1)), nan, math.nan), None
        position = own_eta[ETA.position]
        psi = own_eta[ETA["psi"]]
        if setpoint.hold_depth:
            self.hold_depth = own_eta[ETA["z"]] if self.hold_depth is None else self.hold_depth
        else:
            self.hold_depth = None
        if not tracker.initialised:  # no guidance yet: hold position (ACQUIRE: and climb)
            out = self.outputs
            hold = np.zeros(out.size)
            hold[out.position] = position
            hold[out["psi"]] = psi
            pose = np.tile(hold[:, None], (1, len(times)))
            if setpoint.climb:
                rise = self.config.acquire_climb_rate_m_s * (times - t)
                floor = min(self.config.acquire_min_depth_m, position[2])
                pose[out["z"]] = np.maximum(floor, position[2] - rise)
            return Reference.around(pose, np.full(len(times), np.inf), psi), None
        speed = self.config.approach_speed_m_s
        if speed is not None and self._gap is None:
            now = tracker.pose_at(t, psi)
            offset = setpoint.vertical_offset_m or 0.0
            target = docking_reference(now, self.mothership, self.vehicle, offset)[0]
            self._gap = position - target[ETA.position]
        f = tracker.filter
        heading = f.heading
        kernel = self._kernel(spec.dt, spec.horizon)
        args = kernel.inputs  # the kernel's one input, in the order of `_ARGS`
        args[0:3], args[3:6] = f.position, f.velocity
        args[6] = psi if heading is None else heading
        args[7] = f.heading_rate or 0.0
        args[8] = t - f.time
        args[9] = setpoint.vertical_offset_m or 0.0
        args[10], args[11] = self.hold_depth is not None, self.hold_depth or 0.0
        args[12:15] = 0.0 if self._gap is None else self._gap
        args[15], args[16] = speed is not None, speed or 1.0
        args[17] = self.config.approach_time_constant_s
        args[18] = psi
        out = kernel.run()
        if speed is not None:
            self._gap = out["gap_next"].copy()  # the gap one period on: the next step's
        pose = out["pose"].reshape((self.outputs.size, spec.horizon), order="F").copy()
        reference = Reference(pose, out["limit"].copy(), float(pose[-1, 0]))
        return reference, out["ship_first"].copy()

    @functools.cache  # noqa: B019 (one per phase grid, for the life of the run)
    def _kernel(self, dt: float, horizon: int) -> BufferedCall:
        """The reference over a phase's horizon as one CasADi Function: the tracked ship
        extrapolated at constant velocity and heading rate from its own time (`age` s
        ago), the docking point of each pose plus the setpoint's offset, the depth hold, the
        governed gap (`governed_gap`), the deck's depth limit, and the headings unwrapped
        near the vehicle's (`Reference.around`'s contract)."""
        args = ca.SX.sym("args", _ARGS)
        ship, heading, age, offset = args[0:6], args[6:8], args[8], args[9]
        hold, gap, governor, psi_now = args[10:12], args[12:15], args[15:18], args[18]
        steps = ca.DM(_steps(dt, horizon)).T  # 1 x Np
        tau = age + steps
        psi = heading[0] + tau * heading[1]
        fork, rod = self.mothership.fork.position_m, self.vehicle.docking.rod_tip_m
        dx, dy = fork[0] - rod[0], fork[1] - rod[1]
        c, s = ca.cos(psi), ca.sin(psi)
        ms = [ship[i] + tau * ship[3 + i] for i in range(3)]
        x = ms[0] + (c * dx - s * dy)
        y = ms[1] + (s * dx + c * dy)
        z = ms[2] + fork[2] - self.mothership.fork.entry_height_m - rod[2] - offset
        z = ca.if_else(hold[0], hold[1] + 0 * z, z)
        on, speed, tc = governor[0], governor[1], governor[2]
        norm = ca.sqrt(ca.dot(gap, gap))
        knee = speed * tc
        linear_time = ca.fmax(0.0, (norm - knee) / speed)
        length = ca.if_else(
            steps <= linear_time,
            norm - speed * steps,
            ca.fmin(norm, knee) * ca.exp(-(steps - linear_time) / tc),
        )
        scale = ca.if_else(on * norm > 0, length / norm, 0 * steps)
        x, y, z = x + gap[0] * scale, y + gap[1] * scale, z + gap[2] * scale
        limit = ca.fmin(ms[2] + fork[2] - rod[2], NO_DEPTH_LIMIT_M)
        psi_ref = psi_now + ca.atan2(ca.sin(psi - psi_now), ca.cos(psi - psi_now))
        level = [0 * steps] * (self.outputs.size - 4)  # roll and pitch references: level
        pose = ca.vertcat(x, y, z, *level, psi_ref)
        first = ca.vertcat(ms[0][0], ms[1][0], ms[2][0], 0, 0, psi[0])
        function = ca.Function(
            f"reference_{horizon}",
            [args],
            [pose, limit, gap * scale[0], first],
            ["args"],
            ["pose", "limit", "gap_next", "ship_first"],
        )
        return BufferedCall(function)


#: The reference kernel's input: the tracked ship [position (3), velocity (3)] [m, m/s],
#: [heading, its rate] [rad, rad/s], the estimate's age [s], the setpoint's offset [m], [hold
#: on, held depth m], the governed gap (3) [m], [governor on, speed m/s, time constant s],
#: the vehicle's heading [rad].
_ARGS = 19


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
