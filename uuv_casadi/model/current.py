"""Ocean currents in the earth (NED) frame: constant, with optional Gauss-Markov variation."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uuv_casadi.config import require

KNOT_M_S = 1852.0 / 3600.0


@dataclass(frozen=True)
class GaussMarkov:
    """First-order Gauss-Markov speed variation: b_dot = -b/T + w, stationary std sigma."""

    time_constant_s: float
    sigma_m_s: float

    def __post_init__(self) -> None:
        require(self.time_constant_s > 0, "time_constant_s", "expected a positive time")
        require(self.sigma_m_s >= 0, "sigma_m_s", "expected a non-negative std")


@dataclass(frozen=True)
class CurrentConfig:
    """Horizontal current: flowing *towards* direction_deg (clockwise from north), in knots."""

    direction_deg: float = 0.0
    speed_kn: float = 0.0
    variation: GaussMarkov | None = None

    def __post_init__(self) -> None:
        require(self.speed_kn >= 0, "speed_kn", f"expected a speed >= 0, got {self.speed_kn}")

    @property
    def speed_m_s(self) -> float:
        return self.speed_kn * KNOT_M_S

    @property
    def direction_rad(self) -> float:
        return math.radians(self.direction_deg)

    def velocity_ned(self, speed_m_s: float | None = None) -> np.ndarray:
        """Current velocity [north, east, down] [m/s]."""
        speed = self.speed_m_s if speed_m_s is None else speed_m_s
        beta = self.direction_rad
        return np.array([speed * math.cos(beta), speed * math.sin(beta), 0.0])


class CurrentProcess:
    """A sampled current: the constant mean plus the seeded Gauss-Markov speed variation."""

    def __init__(self, config: CurrentConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._deviation = 0.0

    def step(self, dt: float) -> np.ndarray:
        """Advance by dt [s] (exact discretisation of the GM process) and return v_c [m/s]."""
        gm = self.config.variation
        if gm is not None:
            phi = math.exp(-dt / gm.time_constant_s)
            noise = gm.sigma_m_s * math.sqrt(1.0 - phi**2) * self._rng.standard_normal()
            self._deviation = phi * self._deviation + noise
        return self.velocity()

    def velocity(self) -> np.ndarray:
        speed = max(0.0, self.config.speed_m_s + self._deviation)
        return self.config.velocity_ned(speed)
