"""The current as the DVL measures it: bottom track minus water track, low-passed.

`CurrentSensor` is the simulated measurement: the true NED current plus white noise per
horizontal axis (the vertical component is taken as zero). `CurrentEstimator` is what the
vehicle runs on any measurement, simulated or recorded: a first-order low-pass with time
constant `filter_s` [s]. The MPCs' prediction models use the estimate.
"""

from __future__ import annotations

import numpy as np


class CurrentSensor:
    """The DVL's current measurement [m/s, NED] of a true current, noise 1-sigma
    `noise_m_s` per horizontal axis."""

    def __init__(self, noise_m_s: float, rng: np.random.Generator) -> None:
        self._noise = noise_m_s
        self._rng = rng

    def measure(self, current_true: np.ndarray) -> np.ndarray:
        measured = current_true + self._rng.normal(0.0, self._noise, 3)
        measured[2] = 0.0
        return measured


class CurrentEstimator:
    """Low-passed DVL current [m/s, NED]; starts at `initial` (the current at t = 0)."""

    def __init__(self, initial: np.ndarray, filter_s: float) -> None:
        self.estimate = np.array(initial, dtype=float)
        self._filter_s = filter_s

    def update(self, measured: np.ndarray, dt: float) -> np.ndarray:
        """One measurement [m/s] dt [s] after the last; returns the estimate."""
        self.estimate = self.estimate + (dt / self._filter_s) * (measured - self.estimate)
        return self.estimate
