"""The ``campaign:`` section of a scenario YAML: what a Monte Carlo campaign varies, and how.

Every sampled quantity is a range ``[lo, hi]`` drawn uniformly per trial (``[v, v]`` fixes
it at v); a section or key left out keeps the scenario's own value. SI units, except where
a key says ``_deg`` (degrees) or ``_kn`` (knots).

Current direction convention: the current flows *towards* ``direction_deg``, measured
clockwise from north (`uuv_casadi.model.current.CurrentConfig`). docs/paper.md §9 lists the sea
trials' currents as (direction, speed) pairs without saying whether the direction is where
the current flows to or where it comes from; the towards-convention is assumed here.

This module imports from `uuv_casadi.scenario` only `plant_truth`'s bounds on a multiplier
and an efficiency and `faults`' thruster-failure sampling (the scenario imports it).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import Enum

from uuv_casadi.config import require
from uuv_casadi.scenario.faults import ThrusterFailureSampling
from uuv_casadi.scenario.plant_truth import EFFICIENCY, MAX_SCALE

Range = tuple[float, float]

# docs/paper.md §9: the 20 sea-trial currents, (direction [deg], speed [kn]), in the paper's order.
# Trial 10 (280 deg, 0.50 kn) is the one that failed (a misidentified light array).
TABLE3_CURRENTS: tuple[tuple[float, float], ...] = (
    (46.0, 0.40), (46.0, 0.50), (46.0, 0.34), (316.0, 0.35), (45.0, 0.30),
    (45.0, 0.10), (60.0, 0.15), (100.0, 0.20), (100.0, 0.10), (280.0, 0.50),
    (280.0, 0.50), (280.0, 0.60), (280.0, 0.70), (260.0, 0.66), (260.0, 0.55),
    (180.0, 0.13), (180.0, 0.20), (78.0, 0.10), (85.0, 0.10), (265.0, 0.62),
)  # fmt: skip


class CurrentSet(str, Enum):
    """Named sets of sea-trial currents (direction [deg], speed [kn])."""

    TABLE3 = "table3"


CURRENT_SETS: dict[CurrentSet, tuple[tuple[float, float], ...]] = {
    CurrentSet.TABLE3: TABLE3_CURRENTS
}

PAPER_HEAVE_PERIOD_S = 2.0 * math.pi / 0.008  # 785.4 s: the paper's 12 - sin(0.008 t + 300)


def _check_range(
    value: Range | None, name: str, lo_bound: float = -math.inf, hi_bound: float = math.inf
) -> None:
    """Require `value` (if given) to be a finite [lo, hi] with lo <= hi inside the bounds."""
    if value is None:
        return
    lo, hi = value
    require(
        math.isfinite(lo) and math.isfinite(hi) and lo <= hi,
        name,
        f"expected a range [lo, hi] of finite numbers with lo <= hi, got {list(value)}",
    )
    require(
        lo >= lo_bound and hi <= hi_bound,
        name,
        f"expected a range within [{lo_bound:g}, {hi_bound:g}], got {list(value)}",
    )


@dataclass(frozen=True)
class CurrentSampling:
    """The current of each trial: a named set of conditions, or uniform ranges.

    set: 'table3' = the paper's 20 sea-trial currents (docs/paper.md §9); trial i gets condition
    i mod 20, so every condition runs equally often when the trial count is a multiple of 20.
    direction_deg: [lo, hi], towards-direction clockwise from north (see the module docstring).
    speed_kn: [lo, hi] in knots.
    Give either `set` or both ranges.
    """

    set: CurrentSet | None = None
    direction_deg: Range | None = None
    speed_kn: Range | None = None

    def __post_init__(self) -> None:
        ranges = (self.direction_deg, self.speed_kn)
        if self.set is not None:
            require(
                all(r is None for r in ranges),
                "direction_deg" if self.direction_deg is not None else "speed_kn",
                "not used with 'set'; give either set or direction_deg and speed_kn",
            )
        else:
            require(
                self.direction_deg is not None,
                "direction_deg",
                "missing: give set: table3, or both direction_deg and speed_kn",
            )
            require(
                self.speed_kn is not None,
                "speed_kn",
                "missing: give set: table3, or both direction_deg and speed_kn",
            )
        _check_range(self.direction_deg, "direction_deg", -720.0, 720.0)
        _check_range(self.speed_kn, "speed_kn", 0.0)

    @property
    def conditions(self) -> tuple[tuple[float, float], ...] | None:
        """The named set's (direction_deg, speed_kn) pairs, or None for ranges."""
        return None if self.set is None else CURRENT_SETS[self.set]


@dataclass(frozen=True)
class HeaveSampling:
    """The mother ship's heave: depth = mean_depth_m - A sin(2 pi t / T + phase) [m].

    Replaces the prescribed depth expression (or a drifting mother ship's depth law). The
    defaults are the paper's law 12 - sin(0.008 t + 300) (docs/paper.md §8): A = 1 m,
    T = 2 pi / 0.008 = 785.4 s, phase 300 rad.
    amplitude_m [m], period_s [s], phase_rad [rad]: ranges.
    """

    amplitude_m: Range = (1.0, 1.0)
    period_s: Range = (PAPER_HEAVE_PERIOD_S, PAPER_HEAVE_PERIOD_S)
    phase_rad: Range = (300.0, 300.0)
    mean_depth_m: float = 12.0

    def __post_init__(self) -> None:
        require(
            math.isfinite(self.mean_depth_m) and self.mean_depth_m > 0,
            "mean_depth_m",
            f"expected a positive depth, got {self.mean_depth_m}",
        )
        _check_range(self.amplitude_m, "amplitude_m", 0.0, self.mean_depth_m)
        _check_range(self.period_s, "period_s", 1e-3)
        _check_range(self.phase_rad, "phase_rad")


@dataclass(frozen=True)
class StartOffsetSampling:
    """The UUV's start, offset from the scenario's `simulation.uuv_start`.

    x_m, y_m: north / east offsets [m]; depth_m: depth offset [m] (positive deeper);
    heading_deg: heading offset [deg].
    """

    x_m: Range | None = None
    y_m: Range | None = None
    depth_m: Range | None = None
    heading_deg: Range | None = None

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "depth_m", "heading_deg"):
            _check_range(getattr(self, name), name)


@dataclass(frozen=True)
class NoiseScaleSampling:
    """Factors on each sensor's noise levels (1 = the scenario's).

    usbl: noise_base_m and noise_per_m; optical: noise_m and heading_noise_deg;
    navigation: every NavConfig noise.
    """

    usbl: Range | None = None
    optical: Range | None = None
    navigation: Range | None = None

    def __post_init__(self) -> None:
        for name in ("usbl", "optical", "navigation"):
            _check_range(getattr(self, name), name, 0.0)


@dataclass(frozen=True)
class OpticalFaultSampling:
    """Optical misidentification faults (a wrong light array taken for the mother ship's).

    Events are Poisson (rate_hz [1/s]); each offsets every optical fix by a random horizontal
    vector of norm size_m [m] for duration_s [s] at full confidence (`OpticalConfig`).
    """

    rate_hz: Range | None = None
    size_m: Range | None = None
    duration_s: Range | None = None

    def __post_init__(self) -> None:
        _check_range(self.rate_hz, "rate_hz", 0.0)
        _check_range(self.size_m, "size_m", 0.0)
        _check_range(self.duration_s, "duration_s", 1e-6)


@dataclass(frozen=True)
class ModelErrorSampling:
    """The plant's errors against the controller's model, drawn per trial (`plant_truth`).

    Multiplier ranges, each entry drawn independently and uniformly: mass (one number),
    inertia (I_x, I_y, I_z), added_mass, linear_damping, quadratic_damping (one per DOF,
    surge .. yaw; a full matrix as S M S, `plant_truth`), thruster_efficiency (one per
    unit, forward and reverse alike: delivered / commanded thrust). net_buoyancy_pct: a
    range of the offset of B - W [% of the weight]. A group left out is the model's.
    """

    mass: Range | None = None
    inertia: Range | None = None
    added_mass: Range | None = None
    linear_damping: Range | None = None
    quadratic_damping: Range | None = None
    thruster_efficiency: Range | None = None
    net_buoyancy_pct: Range | None = None

    def __post_init__(self) -> None:
        for name in ("mass", "inertia"):
            _check_range(getattr(self, name), name, 1e-3, MAX_SCALE)
        for name in ("added_mass", "linear_damping", "quadratic_damping"):
            _check_range(getattr(self, name), name, 0.0, MAX_SCALE)
        _check_range(self.thruster_efficiency, "thruster_efficiency", *EFFICIENCY)
        _check_range(self.net_buoyancy_pct, "net_buoyancy_pct", -100.0, 100.0)

    @property
    def empty(self) -> bool:
        """Whether no group is sampled (the plant is the model)."""
        return all(getattr(self, f.name) is None for f in dataclasses.fields(self))


@dataclass(frozen=True)
class CampaignConfig:
    """A Monte Carlo campaign over the scenario.

    seed: campaign seed; trial i is drawn from SeedSequence([seed, i]) alone.
    trials / trials_per_condition: the number of trials, in total or per current condition
    (the named set's conditions; 1 condition for ranges). Give at most one; the command
    line's --trials overrides both.
    current, mothership_heave, uuv_start_offset, noise_scale, optical_faults: what varies
    (left out = the scenario's value).
    usbl_dropout_prob: range of the USBL's per-fix dropout probability, in [0, 1).
    model_error: the flown plant's errors against the controller's model (left out: the
    plant is the model).
    thruster_failure: one thruster fault per trial, its unit and time drawn
    (`scenario.faults.ThrusterFailureSampling`; left out: the scenario's own faults only).
    """

    seed: int = 0
    trials: int | None = None
    trials_per_condition: int | None = None
    current: CurrentSampling | None = None
    mothership_heave: HeaveSampling | None = None
    uuv_start_offset: StartOffsetSampling | None = None
    noise_scale: NoiseScaleSampling | None = None
    usbl_dropout_prob: Range | None = None
    optical_faults: OpticalFaultSampling | None = None
    model_error: ModelErrorSampling | None = None
    thruster_failure: ThrusterFailureSampling | None = None

    def __post_init__(self) -> None:
        require(self.seed >= 0, "seed", f"expected a seed >= 0, got {self.seed}")
        require(
            self.trials is None or self.trials >= 1,
            "trials",
            f"expected a positive number of trials, got {self.trials}",
        )
        require(
            self.trials_per_condition is None or self.trials_per_condition >= 1,
            "trials_per_condition",
            f"expected a positive number of trials, got {self.trials_per_condition}",
        )
        require(
            self.trials is None or self.trials_per_condition is None,
            "trials_per_condition",
            "give either trials or trials_per_condition, not both",
        )
        _check_range(self.usbl_dropout_prob, "usbl_dropout_prob", 0.0, 0.999)

    @property
    def n_conditions(self) -> int:
        """Number of current conditions the trials cycle through (1 without a named set)."""
        conditions = None if self.current is None else self.current.conditions
        return 1 if conditions is None else len(conditions)

    @property
    def total_trials(self) -> int | None:
        """The configured number of trials, or None if the section gives none."""
        if self.trials is not None:
            return self.trials
        if self.trials_per_condition is not None:
            return self.trials_per_condition * self.n_conditions
        return None
