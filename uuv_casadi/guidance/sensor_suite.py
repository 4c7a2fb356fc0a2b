"""The vehicle's sensors as one suite: what they are (`SensorSettings`, the scenario's
``sensors:`` section) and what they deliver each sensor tick.

Per tick the suite reads own-ship navigation, lets the guidance sensors see the true
geometry, and hands their fixes to the mother-ship tracker. Adding a sensor is its class
and config in `guidance.sensors`, a field here and a line in `period` (and, for a new kind
of fix, a fuse method on the tracker).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uuv_casadi.guidance.mothership_tracker import MothershipTracker
from uuv_casadi.guidance.sensors import (
    NavConfig,
    NavigationSensor,
    OpticalConfig,
    OpticalSensor,
    UsblConfig,
    UsblSensor,
)
from uuv_casadi.model.layout import ETA, ETA_NAMES, NAVIGATION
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
        self._navigation_sigma_m = settings.navigation.position_sigma_m()

    def navigate(self, nav_truth: np.ndarray) -> np.ndarray:
        """Own-ship navigation [eta; nu] (`NAVIGATION` layout) from the true state in it."""
        return self.navigation.measure(nav_truth)

    def period(
        self,
        times: list[float],
        nav_truths: np.ndarray,
        mothership_etas: np.ndarray,
        tracker: MothershipTracker,
    ) -> np.ndarray:
        """The sensor ticks of one control period at `times` [s] (nav_truths: the true
        state per tick in the `NAVIGATION` layout, ticks x 12; mothership_etas: ticks x 6):
        navigation for every tick in one draw (the same random stream as one draw per
        tick), then per tick the guidance fixes of the true geometry, fused by `tracker`
        (which predicts to each fix itself); returns own navigation at the last tick."""
        owns = self.navigation.measure_many(nav_truths)
        psi = ETA["psi"]
        for k, t in enumerate(times):
            eta, own_eta, ship = nav_truths[k, _ETA], owns[k, _ETA], mothership_etas[k]
            tracker.record_navigation(t, own_eta)
            fix = self.usbl.step(t, eta, ship)
            if fix is not None:  # the acoustic link also reports the ship's heading (assumed)
                tracker.fuse_usbl(fix, self.usbl, own_eta, ship[psi], self._navigation_sigma_m)
            fix = self.optical.step(t, eta, ship)
            if fix is not None:
                tracker.fuse_optical(fix, self.optical, own_eta, self._navigation_sigma_m)
        return owns[-1]
