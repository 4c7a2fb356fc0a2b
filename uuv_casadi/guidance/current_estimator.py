"""The current as the DVL measures it: bottom track minus water track, low-passed.

The measurement is the true NED current plus white noise per horizontal axis (the
vertical component is taken as zero); a first-order low-pass with time constant
`filter_s` [s] smooths it. The MPCs' prediction models use the estimate.
"""

from __future__ import annotations

import numpy as np


class CurrentEstimator:
    """Low-passed DVL current [m/s, NED]; starts at `initial` (the current at t = 0)."""

    def __init__(
        self, initial: np.ndarray, noise_m_s: float, filter_s: float, rng: np.random.Generator
    ) -> None:
        self.estimate = np.array(initial, dtype=float)
        self._noise = noise_m_s
        self._filter_s = filter_s
        self._rng = rng

    def update(self, current_true: np.ndarray, dt: float) -> np.ndarray:
        """One measurement of `current_true` [m/s] after dt [s]; returns the estimate."""
        measured = current_true + self._rng.normal(0.0, self._noise, 3)
        measured[2] = 0.0
        self.estimate = self.estimate + (dt / self._filter_s) * (measured - self.estimate)
        return self.estimate
