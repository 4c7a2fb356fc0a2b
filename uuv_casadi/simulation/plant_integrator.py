"""Advance the plant over one control period with one CasADi call.

A fixed-step RK4 (CasADi's 'rk' integrator) on the plant's own step (<= `max_step_s`),
with the thrust command interpolated linearly over the period (ZOH: start = end),
expanded into one SX Function (the same numbers as the MX integrator, in half the time).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from uuv_casadi.buffered import BufferedCall
from uuv_casadi.model.plant import PlantModel


class PlantIntegrator:
    """x(t + dt) for a ramped thrust command; one integrator per substep count, built once."""

    def __init__(self, plant: PlantModel, max_step_s: float = 0.02) -> None:
        if not max_step_s > 0:
            raise ValueError(f"max_step_s must be positive, got {max_step_s}")
        self.plant = plant
        self.max_step_s = max_step_s
        self._integrators: dict[tuple[int, int], BufferedCall] = {}

    def _integrator(self, substeps: int, outputs: int = 1) -> BufferedCall:
        key = (substeps, outputs)
        if key not in self._integrators:
            n, k = self.plant.n_states, self.plant.n_thrusters
            x = ca.MX.sym("x", n)
            p = ca.MX.sym("p", 2 * k + 4)  # T_start, T_end, current, dt
            s = ca.MX.sym("s")  # normalised time in [0, 1]
            t_start, t_end, current, dt = p[:k], p[k : 2 * k], p[2 * k : 2 * k + 3], p[-1]
            thrust = t_start + s * (t_end - t_start)
            ode = dt * self.plant.rhs(x, thrust, current)
            grid = [(i + 1) / outputs for i in range(outputs)]
            steps = {"number_of_finite_elements": max(1, substeps // outputs), "expand": True}
            rk = ca.integrator(
                "plant_step", "rk", {"x": x, "p": p, "t": s, "ode": ode}, 0.0, grid, steps
            )
            self._integrators[key] = BufferedCall(rk.expand())  # one SX graph: 2x faster
        return self._integrators[key]

    def advance(
        self,
        x: np.ndarray,
        thrust_start: np.ndarray,
        thrust_end: np.ndarray,
        current_ned: np.ndarray,
        dt: float,
    ) -> np.ndarray:
        """State after dt [s] with the command ramping thrust_start -> thrust_end [N]."""
        return self.advance_grid(x, thrust_start, thrust_end, current_ned, dt, 1)[:, -1]

    def advance_grid(
        self,
        x: np.ndarray,
        thrust_start: np.ndarray,
        thrust_end: np.ndarray,
        current_ned: np.ndarray,
        dt: float,
        outputs: int,
    ) -> np.ndarray:
        """States at t + dt k / outputs, k = 1..outputs (n x outputs), in one CasADi call."""
        per_output = max(1, math.ceil(dt / outputs / self.max_step_s - 1e-9))
        p = np.concatenate([thrust_start, thrust_end, current_ned, [dt]])
        xf = self._integrator(per_output * outputs, outputs)(x0=x, p=p)["xf"]
        return xf.reshape((self.plant.n_states, outputs), order="F").copy()
