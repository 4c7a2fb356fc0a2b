"""The segmented docking strategy (paper §1) as an explicit state machine.

Stage 1 (LONG_RANGE, USBL) closes in behind and above the mother ship; stage 2 (optical)
aligns above the fork (APPROACH), then descends in phases against the mother ship's heave:
HOVER (hold depth) while it ascends, FOLLOW while it descends, PRESS_DOWN once the rod tip
is below the final threshold, until DOCKED. FAILED and DOCKED are absorbing. ABORT (a
thruster failure left a controlled DOF without authority, `abort`) backs off from the
station at a held depth for `MissionConfig.abort_hold_s`, then fails the mission as
`thruster_failure_abort`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from uuv_casadi.config import require
from uuv_casadi.formulation.phase import Phase


class Stage(enum.Enum):
    ACQUIRE = "acquire"
    LONG_RANGE = "long_range"
    APPROACH = "approach"
    HOVER = "hover"
    FOLLOW = "follow"
    PRESS_DOWN = "press_down"
    DOCKED = "docked"
    FAILED = "failed"
    ABORT = "abort"  # last: the log's stage codes of the others unchanged


class FailureCause(str, enum.Enum):
    """Why a mission did not dock; the value is what metrics, events and trial rows say.

    The state machine decides the first five and `thruster_failure_abort` (a thruster
    failure left a controlled DOF without authority: the mission backed off and gave up,
    `MissionStateMachine.abort`); the loop the others (`capsized`: the true
    |roll| or |pitch| passed `MissionConfig.attitude_limit_deg`; `controller_lost`: an
    out-of-process controller died or hung; `error`: any other exception mid-run;
    `diverged`: the plant's state became non-finite; `interrupted`: Ctrl-C; `not_docked`:
    the run ended without a cause)."""

    GUIDANCE_LOST = "guidance_lost"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    SENSOR_FAULT = "sensor_fault"
    CONTROLLER_FAILED = "controller_failed"
    THRUSTER_FAILURE_ABORT = "thruster_failure_abort"
    CAPSIZED = "capsized"
    CONTROLLER_LOST = "controller_lost"
    ERROR = "error"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"
    NOT_DOCKED = "not_docked"

    def __str__(self) -> str:
        return self.value


TERMINAL_STAGES = frozenset({Stage.DOCKED, Stage.FAILED})
_DESCENT_EVENTS = {Stage.HOVER: "hover", Stage.FOLLOW: "follow", Stage.PRESS_DOWN: "press_down"}


@dataclass(frozen=True)
class MissionConfig:
    """Thresholds of the docking strategy (m, s, m/s).

    switch_xy_threshold_m bounds |longitudinal| and |lateral| error for the stage-1 -> 2
    switch; align_tolerance_m bounds the horizontal error norm needed to descend or press;
    success_xy_m bounds |longitudinal| and |lateral| error for DOCKED (paper's criterion).
    press_hysteresis_m: PRESS_DOWN is kept until the height exceeds final_threshold_m by it.
    long_range_offset_m: vertical offset above the docking point tracked in stage 1 (not
    given by the paper; the paper's start is ~7 m above the mother ship).
    approach_speed_m_s, approach_time_constant_s: reference governor of the simulation: the
    reference closes the initial gap to the docking point at most this fast, the last
    speed * time_constant metres exponentially (None: a step, as in the paper).
    PRESS_DOWN lowers the offset to press_offset_m at descent_rate_m_s, like FOLLOW.
    sensor_fault_limit_s: own navigation non-finite for longer than this fails the mission
    (`sensor_fault`); solver_failure_limit_s: failed controller steps in a row for longer
    than this fail it (`controller_failed`) rather than flying the old plan open loop.
    Hysteresis: the descent band is left upwards (back to APPROACH) only band_hysteresis_m
    above descent_band_m; a stage-two stage is kept at least stage_dwell_s before another
    (except HOVER on misalignment, which is immediate); the mother ship counts as rising or
    sinking only when its estimated depth rate exceeds both the deadband and
    ms_vertical_speed_sigmas standard deviations of that estimate.
    ACQUIRE: while the estimator has had no fix acquire_after_s into the run (a start below
    the transponder or out of acoustic coverage) the UUV climbs at acquire_climb_rate_m_s,
    no shallower than acquire_min_depth_m, towards acoustic coverage; once it has had
    fixes, guidance_loss_limit_s without an accepted one enters ACQUIRE too, which then
    tracks long_range_offset_m above the estimated ship (the last fix extrapolated: above
    the transponder is inside acoustic coverage, and clear of the deck). guidance_lost fires
    only after acquire_limit_s in ACQUIRE without a fix; the next accepted fix resumes
    LONG_RANGE.
    attitude_limit_deg: the true |roll| or |pitch| beyond which the vehicle has capsized
    (or pitched over) and the run ends as `capsized` [deg, < 90: pitch is singular there].
    abort_back_off_m, abort_hold_s: a thruster failure that leaves a controlled DOF
    without authority (ABORT) moves the reference abort_back_off_m behind the vehicle
    along the mother ship's heading, no deeper than the vehicle is and at least
    hover_offset_m above the docking point (`mission.reference`), at approach_speed_m_s;
    the mission fails as `thruster_failure_abort` abort_hold_s after the abort began.
    """

    optical_confident_time_s: float = 3.0
    switch_xy_threshold_m: float = 1.0
    min_confidence: float = 0.5
    hover_offset_m: float = 2.0
    descent_band_m: float = 2.5
    final_threshold_m: float = 0.6
    align_tolerance_m: float = 0.5
    ms_vertical_speed_deadband_m_s: float = 0.005
    success_xy_m: float = 0.5
    t_max_s: float = 1500.0
    guidance_loss_limit_s: float = 20.0
    descent_rate_m_s: float = 0.05
    press_offset_m: float = -0.2
    press_hysteresis_m: float = 0.2
    long_range_offset_m: float = 5.0
    approach_speed_m_s: float | None = 0.2
    approach_time_constant_s: float = 10.0
    sensor_fault_limit_s: float = 1.0
    solver_failure_limit_s: float = 2.0
    band_hysteresis_m: float = 0.3
    stage_dwell_s: float = 2.0
    ms_vertical_speed_sigmas: float = 1.0
    acquire_after_s: float = 2.0
    acquire_limit_s: float = 120.0
    acquire_climb_rate_m_s: float = 0.2
    acquire_min_depth_m: float = 1.0
    attitude_limit_deg: float = 60.0
    abort_back_off_m: float = 5.0
    abort_hold_s: float = 30.0

    def __post_init__(self) -> None:
        for name in ("switch_xy_threshold_m", "align_tolerance_m", "success_xy_m", "t_max_s"):
            require(getattr(self, name) > 0, name, f"expected > 0, got {getattr(self, name)}")
        for name in ("optical_confident_time_s", "hover_offset_m", "long_range_offset_m"):
            require(getattr(self, name) >= 0, name, f"expected >= 0, got {getattr(self, name)}")
        require(
            0 <= self.min_confidence <= 1,
            "min_confidence",
            f"expected a confidence in [0, 1], got {self.min_confidence}",
        )
        require(self.band_hysteresis_m >= 0, "band_hysteresis_m", "expected >= 0 m")
        require(self.acquire_limit_s > 0, "acquire_limit_s", "expected a positive time (s)")
        require(self.acquire_after_s >= 0, "acquire_after_s", "expected >= 0 s")
        require(self.acquire_climb_rate_m_s > 0, "acquire_climb_rate_m_s", "expected > 0 m/s")
        require(self.acquire_min_depth_m >= 0, "acquire_min_depth_m", "expected >= 0 m")
        require(
            0 < self.attitude_limit_deg < 90,
            "attitude_limit_deg",
            f"expected an angle in (0, 90) deg, got {self.attitude_limit_deg}",
        )
        require(self.stage_dwell_s >= 0, "stage_dwell_s", "expected >= 0 s")
        require(self.abort_back_off_m >= 0, "abort_back_off_m", "expected >= 0 m")
        require(self.abort_hold_s > 0, "abort_hold_s", "expected a positive time (s)")
        require(self.ms_vertical_speed_sigmas >= 0, "ms_vertical_speed_sigmas", "expected >= 0")
        require(
            0 < self.final_threshold_m < self.descent_band_m,
            "final_threshold_m",
            "expected 0 < final_threshold_m < descent_band_m",
        )
        require(self.descent_rate_m_s > 0, "descent_rate_m_s", "expected a positive rate")
        require(self.guidance_loss_limit_s > 0, "guidance_loss_limit_s", "expected > 0 s")
        require(self.press_offset_m <= 0, "press_offset_m", "expected an offset <= 0")
        require(self.press_hysteresis_m >= 0, "press_hysteresis_m", "expected >= 0")
        require(
            self.approach_speed_m_s is None or self.approach_speed_m_s > 0,
            "approach_speed_m_s",
            "expected a positive speed or null",
        )
        require(self.approach_time_constant_s > 0, "approach_time_constant_s", "expected > 0 s")
        require(self.sensor_fault_limit_s > 0, "sensor_fault_limit_s", "expected > 0 s")
        require(self.solver_failure_limit_s > 0, "solver_failure_limit_s", "expected > 0 s")
        require(
            self.ms_vertical_speed_deadband_m_s >= 0,
            "ms_vertical_speed_deadband_m_s",
            "expected >= 0",
        )


@dataclass(frozen=True)
class MetricBands:
    """How a docking run is scored (`metrics.docking`, the scenario's ``metrics:``): the
    convergence bands on the position errors [m] and the heading error [deg], and the
    window of the terminal RMS error before docking contact [s].

    Defined here, beside the mission's own thresholds, so that the scenario (a layer below
    the metrics) can state it. The defaults are the paper's (docs/paper.md §9); the position band
    belongs to the vehicle's scale like `MissionConfig.success_xy_m`.
    """

    position_m: float = 0.5
    heading_deg: float = 2.0
    terminal_window_s: float = 30.0

    def __post_init__(self) -> None:
        require(self.position_m > 0, "position_m", "expected a positive band (m)")
        require(0 < self.heading_deg <= 180, "heading_deg", "expected a band in (0, 180] deg")
        require(self.terminal_window_s > 0, "terminal_window_s", "expected a positive window")

    def band(self, axis: str) -> float:
        """The band for `axis` in the error's own unit (m, or rad for psi)."""
        return math.radians(self.heading_deg) if axis == "psi" else self.position_m


@dataclass(frozen=True)
class MissionObservation:
    """What the mission logic sees at one instant (from the estimator and the simulator).

    rel_xy_error_m: (longitudinal, lateral) error of the rod tip w.r.t. the fork in the mother
    ship frame (m). rel_height_m: rod tip height above the fork entry (m, positive above).
    ms_vertical_speed_m_s: mother ship depth rate (m/s, positive descending), and
    ms_vertical_speed_sigma_m_s the standard deviation of that estimate.
    optical_confidence: 0 without an optical fix. time_since_fix_s: since any used fix (s).
    navigation_fault_s / solver_fault_s: how long own navigation has been non-finite / the
    controller's steps have failed in a row (s, 0 while all is well).
    """

    rel_xy_error_m: tuple[float, float]
    rel_height_m: float
    ms_vertical_speed_m_s: float
    optical_confidence: float
    time_since_fix_s: float
    rod_in_fork: bool = False
    hull_collision: bool = False
    navigation_fault_s: float = 0.0
    solver_fault_s: float = 0.0
    ms_vertical_speed_sigma_m_s: float = 0.0

    @property
    def horizontal_error_m(self) -> float:
        return math.hypot(*self.rel_xy_error_m)


def blind_observation(t: float) -> MissionObservation:
    """No guidance at all by t [s]: no geometry, no fix since the start."""
    return MissionObservation((math.inf, math.inf), math.inf, 0.0, 0.0, t)


@dataclass(frozen=True)
class MissionEvent:
    """One log entry: kind in {'stage_change', 'hover', 'follow', 'press_down', 'docked',
    'failed'}; detail holds e.g. from/to/reason or the failure cause."""

    t: float
    kind: str
    detail: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class Setpoint:
    """Vertical reference for the controller: track `vertical_offset_m` (m above the docking
    point) or, with hold_depth, hold the absolute depth it had when the flag was raised, or,
    with climb, rise (MissionConfig.acquire_*)."""

    vertical_offset_m: float | None
    hold_depth: bool = False
    climb: bool = False  # ACQUIRE: climb towards coverage (used while there is no estimate)
    back_off: bool = False  # ABORT: to the standoff behind the station (`mission.reference`)


class MissionStateMachine:
    """Call `update(t, obs)` once per control step; read `stage`, `phase`, `setpoint`."""

    def __init__(self, config: MissionConfig | None = None) -> None:
        self.config = MissionConfig() if config is None else config
        self._stage = Stage.LONG_RANGE
        self._phase = Phase.LONG
        self._events: list[MissionEvent] = []
        self._t: float | None = None
        self._confident_since: float | None = None
        self._lost_since: float | None = None
        self._heave_decision: Stage | None = None
        self._stage_since = 0.0  # when the current stage began [s]
        self._offset: float | None = self.config.long_range_offset_m
        self._failure_cause: FailureCause | None = None

    @property
    def stage(self) -> Stage:
        return self._stage

    @property
    def phase(self) -> Phase:
        """LONG in LONG_RANGE, SHORT in stage 2; a terminal stage keeps the last phase."""
        return self._phase

    @property
    def events(self) -> list[MissionEvent]:
        return list(self._events)

    @property
    def failure_cause(self) -> FailureCause | None:
        """'timeout', 'collision' or 'guidance_lost' once FAILED, else None."""
        return self._failure_cause

    @property
    def setpoint(self) -> Setpoint:
        """LONG_RANGE: long_range_offset; APPROACH: ramps down at descent_rate to hover_offset;
        HOVER / FAILED: hold depth; FOLLOW: from the height at entry, down at descent_rate
        (floor 0, PRESS_DOWN takes over below final_threshold); PRESS_DOWN: down at
        descent_rate to press_offset; DOCKED: press_offset."""
        if self._stage in (Stage.HOVER, Stage.FAILED):
            return Setpoint(vertical_offset_m=None, hold_depth=True)
        if self._stage is Stage.ABORT:
            return Setpoint(vertical_offset_m=None, hold_depth=True, back_off=True)
        if self._stage is Stage.ACQUIRE:
            return Setpoint(vertical_offset_m=self._offset, climb=True)
        return Setpoint(vertical_offset_m=self._offset, hold_depth=False)

    @property
    def vertical_offset_m(self) -> float | None:
        return self.setpoint.vertical_offset_m

    def acquire(self, t: float) -> Stage:
        """No fix yet at t [s]: ACQUIRE (climb to acoustic coverage) until the first fix,
        failing with `guidance_lost` after acquire_limit_s in ACQUIRE without one."""
        if self._stage in TERMINAL_STAGES:
            return self._stage
        self._t = t
        if self._stage is Stage.ABORT:  # no fix needed to back off
            return self._aborting(t, blind_observation(t))
        return self._search(t, "no_fix", blind_observation(t))

    def _search(self, t: float, reason: str, obs: MissionObservation) -> Stage:
        """ACQUIRE (entered for `reason`), or `guidance_lost` once it has lasted
        acquire_limit_s."""
        if self._stage is not Stage.ACQUIRE:
            self._goto(t, Stage.ACQUIRE, reason, obs)
        elif t - self._stage_since > self.config.acquire_limit_s:
            return self._fail(t, FailureCause.GUIDANCE_LOST, obs)
        return self._stage

    def update(self, t: float, obs: MissionObservation) -> Stage:
        """Advance the mission to time t (s) with observation obs; return the new stage."""
        dt = 0.0 if self._t is None else max(0.0, t - self._t)
        self._t = t
        if self._stage in TERMINAL_STAGES:
            return self._stage
        cfg = self.config
        err_x, err_y = obs.rel_xy_error_m
        if obs.hull_collision:
            return self._fail(t, FailureCause.COLLISION, obs)
        if self._stage is Stage.ABORT:
            return self._aborting(t, obs)
        if obs.rod_in_fork and abs(err_x) < cfg.success_xy_m and abs(err_y) < cfg.success_xy_m:
            self._goto(t, Stage.DOCKED, "rod_in_fork", obs)
            self._log(t, "docked", xy_error_m=obs.rel_xy_error_m)
            return self._stage
        if t > cfg.t_max_s:
            return self._fail(t, FailureCause.TIMEOUT, obs)
        if obs.navigation_fault_s > cfg.sensor_fault_limit_s:
            return self._fail(t, FailureCause.SENSOR_FAULT, obs)
        if obs.solver_fault_s > cfg.solver_failure_limit_s:
            return self._fail(t, FailureCause.CONTROLLER_FAILED, obs)
        if obs.time_since_fix_s > cfg.guidance_loss_limit_s:
            return self._search(t, "fix_lost", obs)
        self._track_confidence(t, obs.optical_confidence)
        if self._stage is Stage.ACQUIRE:  # the first fix: on with the mission
            self._goto(t, Stage.LONG_RANGE, "fix_acquired", obs)
        before = self._stage
        if self._stage is Stage.LONG_RANGE:
            self._long_range(t, obs)
        elif self._lost_since is not None and t - self._lost_since > cfg.guidance_loss_limit_s / 2:
            # Half the failure limit: time left to re-acquire the lights under USBL guidance.
            self._goto(t, Stage.LONG_RANGE, "optical_lost", obs)
        else:
            self._stage_two(t, obs)
        if self._stage is before:
            self._ramp(dt)
        return self._stage

    def _track_confidence(self, t: float, confidence: float) -> None:
        if confidence >= self.config.min_confidence:
            self._lost_since = None
            self._confident_since = t if self._confident_since is None else self._confident_since
        else:
            self._confident_since = None
            self._lost_since = t if self._lost_since is None else self._lost_since

    def _long_range(self, t: float, obs: MissionObservation) -> None:
        cfg = self.config
        confident = (
            self._confident_since is not None
            and t - self._confident_since >= cfg.optical_confident_time_s
        )
        near = all(abs(e) < cfg.switch_xy_threshold_m for e in obs.rel_xy_error_m)
        if confident and near:
            self._goto(t, Stage.APPROACH, "optical_acquired", obs)

    def _stage_two(self, t: float, obs: MissionObservation) -> None:
        """Above the band: APPROACH. In it: HOVER while misaligned; PRESS_DOWN when aligned
        below the final threshold; else the last heave decision (HOVER if the mother ship
        was last seen ascending beyond the deadband, FOLLOW if descending), kept while its
        speed is inside the deadband; FOLLOW before any decision (a steady ship is safe)."""
        cfg = self.config
        h, vz = obs.rel_height_m, obs.ms_vertical_speed_m_s
        aligned = obs.horizontal_error_m < cfg.align_tolerance_m
        pressing = self._stage is Stage.PRESS_DOWN
        certain = max(  # beyond the deadband and the estimate's own uncertainty
            cfg.ms_vertical_speed_deadband_m_s,
            cfg.ms_vertical_speed_sigmas * obs.ms_vertical_speed_sigma_m_s,
        )
        if vz < -certain:
            self._heave_decision = Stage.HOVER
        elif vz > certain:
            self._heave_decision = Stage.FOLLOW
        band = cfg.descent_band_m + (
            0.0 if self._stage is Stage.APPROACH else cfg.band_hysteresis_m
        )
        if h > band:
            target, reason = Stage.APPROACH, "above_band"
        elif not aligned:
            target, reason = Stage.HOVER, "misaligned"
        elif h < cfg.final_threshold_m + (cfg.press_hysteresis_m if pressing else 0.0):
            target, reason = Stage.PRESS_DOWN, "below_final_threshold"
        elif self._heave_decision is Stage.HOVER:
            target, reason = Stage.HOVER, "ms_ascending"
        else:
            target, reason = Stage.FOLLOW, "ms_descending_or_steady"
        if target is self._stage:
            return
        urgent = target is Stage.HOVER and reason == "misaligned"
        if urgent or t - self._stage_since >= cfg.stage_dwell_s:
            self._goto(t, target, reason, obs)

    def _goto(self, t: float, stage: Stage, reason: str, obs: MissionObservation) -> None:
        cfg = self.config
        self._log(t, "stage_change", **{"from": self._stage, "to": stage, "reason": reason})
        self._stage = stage
        self._stage_since = t
        if stage not in TERMINAL_STAGES:
            self._phase = Phase.LONG if stage in (Stage.LONG_RANGE, Stage.ACQUIRE) else Phase.SHORT
        if stage in (Stage.LONG_RANGE, Stage.ACQUIRE):
            self._offset = cfg.long_range_offset_m
        elif stage is Stage.APPROACH:
            self._offset = max(obs.rel_height_m, cfg.hover_offset_m)
        elif stage is Stage.FOLLOW:
            self._offset = max(obs.rel_height_m, 0.0)
        elif stage is Stage.PRESS_DOWN:
            self._offset = max(min(obs.rel_height_m, cfg.final_threshold_m), cfg.press_offset_m)
        elif stage is Stage.DOCKED:
            self._offset = cfg.press_offset_m
        if stage in _DESCENT_EVENTS:
            self._log(
                t,
                _DESCENT_EVENTS[stage],
                reason=reason,
                rel_height_m=obs.rel_height_m,
                ms_vertical_speed_m_s=obs.ms_vertical_speed_m_s,
            )

    def _ramp(self, dt: float) -> None:
        """Lower the tracked offset at descent_rate toward the current stage's floor."""
        floors = {
            Stage.APPROACH: self.config.hover_offset_m,
            Stage.FOLLOW: 0.0,
            Stage.PRESS_DOWN: self.config.press_offset_m,
        }
        floor = floors.get(self._stage)
        if floor is not None and self._offset is not None:
            self._offset = max(floor, self._offset - self.config.descent_rate_m_s * dt)

    def abort(self, t: float, reason: str, **detail: object) -> Stage:
        """Abort the docking at t [s] for `reason` (an event ``abort`` with `detail`):
        ABORT, which backs off (`setpoint`) and fails the mission as
        `thruster_failure_abort` `MissionConfig.abort_hold_s` later (a collision before
        still fails it as `collision`). A terminal or aborting mission is left as it is."""
        if self._stage in TERMINAL_STAGES or self._stage is Stage.ABORT:
            return self._stage
        self._log(t, "stage_change", **{"from": self._stage, "to": Stage.ABORT, "reason": reason})
        self._log(t, "abort", reason=reason, **detail)
        self._stage, self._stage_since = Stage.ABORT, t
        return self._stage

    def _aborting(self, t: float, obs: MissionObservation) -> Stage:
        if t - self._stage_since >= self.config.abort_hold_s - 1e-9:
            return self._fail(t, FailureCause.THRUSTER_FAILURE_ABORT, obs)
        return self._stage

    def note(self, t: float, kind: str, **detail: object) -> None:
        """Log an event of the vehicle's software besides the mission logic (e.g. the
        thruster-health detector's ``thruster_failed``) among the mission's events."""
        self._log(t, kind, **detail)

    def _fail(self, t: float, cause: FailureCause, obs: MissionObservation) -> Stage:
        self._goto(t, Stage.FAILED, cause.value, obs)
        self._failure_cause = cause
        self._log(t, "failed", cause=cause.value)
        return self._stage

    def _log(self, t: float, kind: str, **detail: object) -> None:
        self._events.append(MissionEvent(t, kind, dict(detail)))
