"""A scenario's ``faults:`` timeline: what goes wrong with the vehicle, and when.

Each entry states `t_s` [s] (when it happens: from the first control tick at or after it),
optionally ``since: start | short`` (what `t_s` counts from: the run's start, the default,
or the switch to the close-range phase; a fault relative to a switch that never comes
never fires) and exactly one of:

- ``thruster: NAME, kind: stop | stuck | degraded`` (``share: k`` with degraded): the unit
  (by the vehicle file's name) stops (its propeller stops turning: no thrust, its rpm
  reads zero), sticks at its last command's thrust, or delivers k x the thrust its rpm
  would give (k in [0, 1]; it turns at the commanded rpm, so its rpm feedback cannot
  tell, like an efficiency loss);
- ``net_buoyancy_step_pct: x``: B - W changes by x % of the (flown) weight at the CB (a
  payload dropped: x > 0; a compartment flooded: x < 0), the mass unchanged;
- ``usbl_bias_m: [dx, dy, dz]``: a constant bias [m, NED] on every USBL fix's relative
  position from t;
- ``dvl_bias_m_s: [vx, vy, vz]``: a constant bias [m/s, NED] on the DVL's current
  measurement from t;
- ``navigation_drift_m_s: [vx, vy, vz]``: own navigation's position drifting at this
  rate [m/s, NED] from t (an inertial navigation losing its aiding).

Faults change the plant (the truth) and the sensors, never the controller's model.
`check_faults` refuses, with one line naming the file and the ``faults[i].*`` key, a
thruster the vehicle does not have or a time outside the run; the entry's own checks
(`FaultConfig`) refuse an unknown key or kind, a negative share, two faults in one entry.
A campaign draws one thruster fault per trial with `ThrusterFailureSampling` (a
``campaign: thruster_failure:`` section, `check_failure_sampling`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Literal

from uuv_casadi.config import require
from uuv_casadi.errors import ConfigError
from uuv_casadi.model.params import Vec3, VehicleParams

#: Largest |net_buoyancy_step_pct| [%]: beyond it the vehicle is another one.
MAX_BUOYANCY_STEP_PCT = 50.0
#: Largest sensor bias or drift magnitude per axis [m or m/s].
MAX_BIAS = 100.0


class FaultKind(enum.Enum):
    """What a thruster fault does to the unit."""

    STOP = "stop"
    STUCK = "stuck"
    DEGRADED = "degraded"


class FaultSince(enum.Enum):
    """What a fault's `t_s` counts from: the run's start, or the switch to the close-range
    (short) phase."""

    START = "start"
    SHORT = "short"


#: The keys of which an entry states exactly one (besides t_s, and kind / share).
WHAT = ("thruster", "net_buoyancy_step_pct", "usbl_bias_m", "dvl_bias_m_s", "navigation_drift_m_s")


@dataclass(frozen=True)
class FaultConfig:
    """One ``faults:`` entry (module docstring)."""

    t_s: float
    thruster: str | None = None
    kind: FaultKind | None = None
    share: float | None = None
    net_buoyancy_step_pct: float | None = None
    usbl_bias_m: Vec3 | None = None
    dvl_bias_m_s: Vec3 | None = None
    navigation_drift_m_s: Vec3 | None = None
    since: FaultSince = FaultSince.START

    def __post_init__(self) -> None:
        require(self.t_s >= 0, "t_s", f"expected a time >= 0 s, got {self.t_s:g}")
        stated = [key for key in WHAT if getattr(self, key) is not None]
        require(
            len(stated) == 1,
            stated[1] if len(stated) > 1 else "t_s",
            f"expected exactly one of {', '.join(WHAT)} per entry, got "
            + (", ".join(stated) if stated else "none"),
        )
        if self.thruster is None:
            for key in ("kind", "share"):
                require(getattr(self, key) is None, key, "expected only with thruster:")
        else:
            require(self.kind is not None, "kind", "expected stop, stuck or degraded")
        degraded = self.kind is FaultKind.DEGRADED
        require(self.share is not None or not degraded, "share", "expected one with degraded")
        require(self.share is None or degraded, "share", "expected only with kind: degraded")
        if self.share is not None:
            require(0 <= self.share <= 1, "share", f"expected in [0, 1], got {self.share:g}")
        if self.net_buoyancy_step_pct is not None:
            pct = self.net_buoyancy_step_pct
            require(
                abs(pct) <= MAX_BUOYANCY_STEP_PCT,
                "net_buoyancy_step_pct",
                f"expected within +-{MAX_BUOYANCY_STEP_PCT:g} % of the weight, got {pct:g}",
            )
        for key in ("usbl_bias_m", "dvl_bias_m_s", "navigation_drift_m_s"):
            value = getattr(self, key)
            if value is not None:
                big = max(abs(v) for v in value)
                require(big <= MAX_BIAS, key, f"expected each axis within +-{MAX_BIAS:g}")

    @property
    def what(self) -> str:
        """The fault's name in events and metrics: thruster_stop, ..., usbl_bias_m, ..."""
        if self.kind is not None:
            return f"thruster_{self.kind.value}"
        return next(key for key in WHAT if getattr(self, key) is not None)


def check_faults(
    faults: tuple[FaultConfig, ...], vehicle: VehicleParams, source: str, duration_s: float
) -> None:
    """Refuse a fault on a thruster `vehicle` does not have, or one at or after the run's
    end `duration_s` [s] (it would never fire; a time since the phase switch: at or after
    the end counted from t = 0): `ConfigError` naming `source` and the key."""
    names = [unit.name for unit in vehicle.thrusters.units]
    for i, fault in enumerate(faults):
        if fault.thruster is not None and fault.thruster not in names:
            raise ConfigError(
                source, f"faults[{i}].thruster",
                f"no such thruster {fault.thruster!r} (the vehicle's are {', '.join(names)})",
            )  # fmt: skip
        if fault.t_s >= duration_s:
            raise ConfigError(
                source, f"faults[{i}].t_s",
                f"expected a time before the run's end (simulation.duration_s = "
                f"{duration_s:g} s), got {fault.t_s:g}",
            )  # fmt: skip


@dataclass(frozen=True)
class ThrusterFailureSampling:
    """A campaign's ``thruster_failure:``: one thruster fault per trial, of `kind` (with a
    `share` range for degraded), on a unit drawn uniformly among `units` (the vehicle
    file's names, or all) at a time drawn uniformly in `t_s` [s], counted `since` the
    start or the switch to the close-range phase."""

    t_s: tuple[float, float]
    kind: FaultKind = FaultKind.STOP
    units: Literal["all"] | tuple[str, ...] = "all"
    since: FaultSince = FaultSince.START
    share: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        lo, hi = self.t_s
        require(
            math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi,
            "t_s",
            f"expected a range [lo, hi] of times with 0 <= lo <= hi, got {list(self.t_s)}",
        )
        degraded = self.kind is FaultKind.DEGRADED
        require(self.share is not None or not degraded, "share", "expected one with degraded")
        require(self.share is None or degraded, "share", "expected only with kind: degraded")
        if self.share is not None:
            a, b = self.share
            require(0 <= a <= b <= 1, "share", f"expected 0 <= lo <= hi <= 1, got {[a, b]}")
        if self.units != "all":
            require(len(self.units) > 0, "units", "expected at least one unit (or all)")
            for i, name in enumerate(self.units):
                require(name not in self.units[:i], f"units[{i}]", f"{name} is listed twice")

    def unit_names(self, vehicle: VehicleParams) -> tuple[str, ...]:
        """The units a unit is drawn among, in the order stated (all: the vehicle's)."""
        names = tuple(unit.name for unit in vehicle.thrusters.units)
        return names if self.units == "all" else self.units


def check_failure_sampling(
    failure: ThrusterFailureSampling | None, vehicle: VehicleParams, source: str, duration_s: float
) -> None:
    """Refuse a ``campaign.thruster_failure`` naming a thruster `vehicle` does not have, or
    times at or after the run's end (`ConfigError` naming `source` and the key)."""
    if failure is None:
        return
    names = [unit.name for unit in vehicle.thrusters.units]
    key = "campaign.thruster_failure"
    if failure.units != "all":
        for i, name in enumerate(failure.units):
            if name not in names:
                raise ConfigError(
                    source, f"{key}.units[{i}]",
                    f"no such thruster {name!r} (the vehicle's are {', '.join(names)})",
                )  # fmt: skip
    if failure.t_s[1] >= duration_s:
        raise ConfigError(
            source, f"{key}.t_s",
            f"expected times before the run's end (simulation.duration_s = {duration_s:g} s), "
            f"got {list(failure.t_s)}",
        )  # fmt: skip
