"""The vehicle's sensors as one suite: what they are (`SensorSettings`, the scenario's
``sensors:`` section) and what they deliver each sensor tick.

Per tick the suite reads own-ship navigation and lets the guidance sensors see the true
geometry: a `SensorTick`, which the vehicle's software fuses (`mission.onboard`) exactly as
it fuses a recorded one. Adding a sensor is its class and config in `guidance.sensors`, a
field here and a line in `period` (and, for a new kind of fix, a fuse method on the
tracker).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uuv_casadi.guidance.sensors import (
    NavConfig,
    NavigationSensor,
    OpticalConfig,
    OpticalSensor,
    RelativeFix,
    UsblConfig,
    UsblSensor,
)
from uuv_casadi.model.layout import ETA_NAMES, NAVIGATION
from uuv_casadi.model.mothership import MothershipParams
from uuv_casadi.model.params import VehicleParams

_ETA = NAVIGATION.span(ETA_NAMES)  # the pose in a navigation vector, as a slice


@dataclass(frozen=True)
class SensorSettings:
    usbl: UsblConfig = field(default_factory=UsblConfig)
    optical: OpticalConfig = field(default_factory=OpticalConfig)
    navigation: NavConfig = field(default_factory=NavConfig)


@dataclass(frozen=True)
class SensorStreams:
    """One random generator per sensor, so adding one leaves the others' draws unchanged."""

    usbl: np.random.Generator
    optical: np.random.Generator
    navigation: np.random.Generator


@dataclass(frozen=True)
class FixReading:
    """One guidance fix as delivered, with the 1-sigma noise [m] its sensor states for it
    (every axis, or per axis)."""

    fix: RelativeFix
    sigma_m: float | np.ndarray


@dataclass(frozen=True)
class SensorTick:
    """What the vehicle's sensors deliver at one instant t [s]: own navigation [eta; nu]
    (`NAVIGATION` layout) and the guidance fixes due then (USBL before camera)."""

    t: float
    navigation: np.ndarray
    fixes: tuple[FixReading, ...] = ()


class SensorSuite:
    """USBL, camera and navigation of one vehicle docking onto one mother ship."""

    def __init__(
        self,
        settings: SensorSettings,
        streams: SensorStreams,
        vehicle: VehicleParams,
        mothership: MothershipParams,
    ) -> None:
        self.usbl = UsblSensor(settings.usbl, streams.usbl, mothership.usbl_transponder_m)
        self.optical = OpticalSensor(
            settings.optical, streams.optical, vehicle.docking.camera_m, mothership.light_array_m
        )
        self.navigation = NavigationSensor(settings.navigation, streams.navigation)

    def navigate(self, nav_truth: np.ndarray) -> np.ndarray:
        """Own-ship navigation [eta; nu] (`NAVIGATION` layout) from the true state in it."""
        return self.navigation.measure(nav_truth)

    def period(
        self, times: list[float], nav_truths: np.ndarray, mothership_etas: np.ndarray
    ) -> list[SensorTick]:
        """The sensor ticks of one control period at `times` [s] (nav_truths: the true
        state per tick in the `NAVIGATION` layout, ticks x 12; mothership_etas: ticks x 6):
        navigation for every tick in one draw (the same random stream as one draw per
        tick), then per tick the guidance fixes of the true geometry, USBL before camera."""
        owns = self.navigation.measure_many(nav_truths)
        ticks = []
        for k, t in enumerate(times):
            eta, ship = nav_truths[k, _ETA], mothership_etas[k]
            fixes = []
            fix = self.usbl.step(t, eta, ship)
            if fix is not None:
                fixes.append(FixReading(fix, self.usbl.sigma_m(fix)))
            fix = self.optical.step(t, eta, ship)
            if fix is not None:
                fixes.append(FixReading(fix, self.optical.sigma_m(fix)))
            ticks.append(SensorTick(t, owns[k], tuple(fixes)))
        return ticks
