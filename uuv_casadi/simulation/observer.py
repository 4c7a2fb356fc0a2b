"""What a run shows as it flies (`RunObserver`): the hooks a recorder implements."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from uuv_casadi.controller.interface import Command, Measurement, Reference
from uuv_casadi.guidance.sensor_suite import SensorTick
from uuv_casadi.mission.onboard import Onboard


class RunObserver(Protocol):
    """What a run shows as it flies, beside its timeseries rows (a recorder's hooks)."""

    def started(self, onboard: Onboard) -> None:
        """The vehicle's software at t = 0, before the first sensor tick (its own
        navigation and current estimate)."""

    def sensed(self, tick: SensorTick, used: Sequence[bool], onboard: Onboard) -> None:
        """One sensor instant, per fix whether the estimator used it, and the vehicle's
        software after it (its estimates)."""

    def current_measured(self, t: float, measured: np.ndarray) -> None:
        """One DVL current measurement [m/s, NED] at t [s]."""

    def finished(self, block: dict[str, np.ndarray]) -> None:
        """Timeseries rows finished (`TimeseriesLog.flush`), as columns."""

    def decided(self, t: float, rod_tip: np.ndarray, onboard: Onboard) -> None:
        """The mission logic's decision at t [s] (every one, the last included), on the
        rod tip relative to the fork [m] (contact)."""

    def stepped(
        self,
        t: float,
        measurement: Measurement,
        command: Command,
        reference: Reference,
        onboard: Onboard,
    ) -> None:
        """The controller's step at t [s]: what it measured (the thrusters' rpm feedback
        among it), its command and reference, and the vehicle's software after it."""
