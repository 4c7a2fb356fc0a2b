"""A scenario's ``faults:`` timeline applied to a run (`scenario.faults` says what each
entry means).

Faults change the truth only: the plant (a variant of it with a fault input,
`model.plant.build_plant(faults=True)`, built only for a scenario with a timeline) and what
the sensors deliver; the controller's model, allocation and limits stay the nominal ones.
Each fault fires at the first control tick at or after its `t_s` (since the start, or since
the tick of the switch to the close-range phase for ``since: short``; `FaultTimeline.due`)
and holds from then:

- a stopped unit's propeller stops at once (its rpm and rpm rate set to zero in the state)
  and is driven no more (gate 0): no thrust, and the rpm feedback reads zero;
- a stuck unit's thrust command is held at the last one it received before the fault;
- a degraded unit turns at the commanded rpm and delivers share x the thrust of that rpm
  (the rpm feedback reads the nominal map: it cannot tell);
- a net-buoyancy step adds x % of the flown weight to B at the CB;
- sensor biases add to each USBL fix's relative position / the DVL's current measurement,
  and a navigation drift adds rate x (t - t_fired) to own navigation's position.

Every fault fired is an event (``kind: fault``, with its entry's index, what it is, the
unit, the stated time, and ``since: short`` with the switch's time for a relative one) and a
row of metrics.json's ``faults`` (`fault_record`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from uuv_casadi.guidance.sensor_suite import SensorTick
from uuv_casadi.guidance.sensors import FixSource
from uuv_casadi.model.layout import NAVIGATION, StateLayout, rpm_names
from uuv_casadi.model.plant import PlantModel
from uuv_casadi.scenario import Scenario
from uuv_casadi.scenario.faults import FaultConfig, FaultKind, FaultSince
from uuv_casadi.scenario.plant_truth import flown_plant, flown_vehicle

_POSITION = NAVIGATION.span(("x", "y", "z"))
_EPS_S = 1e-9  # a control tick this close before t_s counts as at it


def fault_plant(scenario: Scenario) -> tuple[PlantModel, str]:
    """The flown plant (`plant_truth.flown_plant`) with the fault input, and its cache
    name; without a ``faults:`` timeline, the flown plant itself."""
    return flown_plant(scenario, faults=bool(scenario.settings.faults))


class _Delivered:
    """The log's thrust map: the rpm's thrust times each unit's share now."""

    def __init__(self, thrust: Any, share: np.ndarray) -> None:
        self._thrust, self._share = thrust, share

    def __call__(self, x: Any) -> np.ndarray:
        return self._share[:, None] * np.asarray(self._thrust(x))


class FaultTimeline:
    """The faults of one run: which fired, and the plant's and sensors' state they left."""

    def __init__(self, scenario: Scenario, layout: StateLayout) -> None:
        faults = scenario.settings.faults
        self.names = [unit.name for unit in scenario.vehicle.thrusters.units]
        n = len(self.names)
        self.weight_N = flown_vehicle(scenario).weight_N
        rpm, rate = rpm_names(n)
        self._rpm, self._rate = layout.index(rpm), layout.index(rate)
        self._pending = list(enumerate(faults))  # fired in time order (`_due`)
        self.share, self.gate, self.buoyancy_N = np.ones(n), np.ones(n), 0.0
        self.stuck: dict[int, float] = {}
        self._last = np.zeros(n)  # the last thrust command per unit [N]
        self.usbl_bias, self.dvl_bias = np.zeros(3), np.zeros(3)
        self._drifts: list[tuple[float, np.ndarray]] = []
        self.events: list[dict[str, Any]] = []

    @classmethod
    def of(cls, scenario: Scenario, layout: StateLayout) -> FaultTimeline | None:
        """The scenario's timeline; None without a ``faults:`` section."""
        return cls(scenario, layout) if scenario.settings.faults else None

    @staticmethod
    def _time(fault: FaultConfig, switch_s: float | None) -> float:
        """When `fault` is due [s]: its `t_s`, or the phase switch's time + `t_s` (never
        before the switch)."""
        if fault.since is FaultSince.START:
            return fault.t_s
        return math.inf if switch_s is None else switch_s + fault.t_s

    def _due(self, t: float, switch_s: float | None) -> list[tuple[int, FaultConfig]]:
        """The pending faults due at control tick t [s], in time order (then as listed)."""
        due = [e for e in self._pending if self._time(e[1], switch_s) <= t + _EPS_S]
        return sorted(due, key=lambda e: self._time(e[1], switch_s))

    def due(self, t: float, switch_s: float | None = None) -> bool:
        """Whether a fault fires at control tick t [s]; `switch_s`: the tick of the switch
        to the close-range phase [s] (None: not yet)."""
        return bool(self._due(t, switch_s))

    def fire(self, t: float, x: np.ndarray, switch_s: float | None = None) -> np.ndarray:
        """Fire every fault due at t [s] on the plant state x; the state after (a stopped
        unit's rpm and rate zero)."""
        x = x.copy()
        for entry, fault in self._due(t, switch_s):
            self._pending.remove((entry, fault))
            event: dict[str, Any] = {"t": t, "kind": "fault", "fault": fault.what}
            event.update(entry=entry, stated_t_s=fault.t_s)
            if fault.since is FaultSince.SHORT:
                event.update(since="short", switch_s=switch_s)
            if fault.thruster is not None:
                event.update(self._thruster(fault, x))
            elif fault.net_buoyancy_step_pct is not None:
                step = fault.net_buoyancy_step_pct / 100.0 * self.weight_N
                self.buoyancy_N += step
                event["net_buoyancy_change_N"] = step
            elif fault.usbl_bias_m is not None:
                self.usbl_bias = self.usbl_bias + fault.usbl_bias_m
                event["bias"] = list(fault.usbl_bias_m)
            elif fault.dvl_bias_m_s is not None:
                self.dvl_bias = self.dvl_bias + fault.dvl_bias_m_s
                event["bias"] = list(fault.dvl_bias_m_s)
            elif fault.navigation_drift_m_s is not None:
                self._drifts.append((t, np.array(fault.navigation_drift_m_s)))
                event["rate_m_s"] = list(fault.navigation_drift_m_s)
            self.events.append(event)
        return x

    def _thruster(self, fault: FaultConfig, x: np.ndarray) -> dict[str, Any]:
        unit = self.names.index(fault.thruster)
        detail: dict[str, Any] = {"unit": fault.thruster}
        if fault.kind is FaultKind.STOP:
            self.gate[unit] = 0.0
            self.stuck.pop(unit, None)
            x[self._rpm[unit]] = x[self._rate[unit]] = 0.0
        elif fault.kind is FaultKind.STUCK:
            self.stuck[unit] = float(self._last[unit])
            detail["thrust_N"] = self.stuck[unit]
        else:
            self.share[unit] = fault.share
            detail["share"] = fault.share
        return detail

    def parameters(self) -> np.ndarray:
        """The plant's fault input [share (n); gate (n); dB] (`model.plant`)."""
        return np.concatenate([self.share, self.gate, [self.buoyancy_N]])

    def commands(self, start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The thrust commands [N] the units receive over a period (a stuck unit's held)."""
        if self.stuck:
            start, end = start.copy(), end.copy()
            for unit, value in self.stuck.items():
                start[unit] = end[unit] = value
        self._last = np.array(end, dtype=float)
        return start, end

    def drift(self, t: float) -> np.ndarray:
        """Own navigation's position error from the drifts fired by t [m, NED]."""
        return sum((rate * (t - t0) for t0, rate in self._drifts), np.zeros(3))

    def sensed(self, ticks: list[SensorTick]) -> list[SensorTick]:
        """The sensor ticks as the faulty sensors deliver them (biases, drift)."""
        if not self._drifts and not self.usbl_bias.any():
            return ticks
        out = []
        for tick in ticks:
            navigation = tick.navigation.copy()
            navigation[_POSITION] += self.drift(tick.t)
            fixes = tuple(
                dataclasses.replace(
                    reading, fix=dataclasses.replace(
                        reading.fix, rel_pos=np.asarray(reading.fix.rel_pos) + self.usbl_bias
                    )
                )
                if reading.fix.source is FixSource.USBL
                else reading
                for reading in tick.fixes
            )  # fmt: skip
            out.append(dataclasses.replace(tick, navigation=navigation, fixes=fixes))
        return out

    def current(self, measured: np.ndarray) -> np.ndarray:
        """The DVL's current measurement [m/s, NED] with its bias."""
        return measured + self.dvl_bias

    def logged(self, plant: PlantModel) -> PlantModel:
        """`plant` with the thrust the log records: what each unit delivers now."""
        return dataclasses.replace(plant, thrust=_Delivered(plant.thrust, self.share.copy()))

    def merged(self, events: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """`events` and the faults fired, in time order (a fault first at a tie)."""
        return sorted(self.events + events, key=lambda e: e["t"])


def fault_record(faults: tuple[FaultConfig, ...], events: list[dict]) -> list[dict[str, Any]]:
    """metrics.json's ``faults``: each entry, what it is, when stated and when it fired
    (None: the run ended before), with the fired event's detail."""
    fired = {e["entry"]: e for e in events if e.get("kind") == "fault"}
    rows = []
    for i, fault in enumerate(faults):
        event = fired.get(i, {})
        detail = {k: v for k, v in event.items() if k not in ("t", "kind", "entry", "fault")}
        detail.pop("stated_t_s", None)
        rows.append(
            {"fault": fault.what, "t_s": fault.t_s, "fired_s": event.get("t"), **detail}
            | ({"unit": fault.thruster} if fault.thruster else {})
            | ({"since": "short"} if fault.since is FaultSince.SHORT else {})
        )
    return rows
