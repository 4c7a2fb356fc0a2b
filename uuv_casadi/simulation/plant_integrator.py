"""Advance the plant over one control period with one call.

Classic RK4 (CasADi's `simpleRK`) on steps of at most `max_step_s`, with the thrust command
interpolated linearly over the period (ZOH: start = end), returning the state on a grid of
`outputs` equal intervals (the sensor ticks). Each interval takes ceil(interval /
max_step_s) steps. The whole period is one SX graph per (steps, outputs), built once;
`compiled=True` runs it as generated C from the content-hashed cache (`codegen.compiled`),
otherwise (or without a C compiler) in CasADi's virtual machine: the same graph, the same
numbers, five times slower. A parametric plant (`model.plant.with_truth`) takes its truth
theta in p after dt: its grids are one Function (one compiled library) for every truth of
its structure, and `cache_key` names the structure, not the truth.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np

from uuv_casadi.buffered import BufferedCall
from uuv_casadi.codegen.cache import build_root
from uuv_casadi.codegen.compiled import compiled_function
from uuv_casadi.codegen.compiler import CodegenError, compiler_available
from uuv_casadi.memo import BuildCache
from uuv_casadi.model.plant import PlantModel

#: Compiled grids by (plant, step, backend, cache folder, grid), kept per process.
_GRIDS: BuildCache[tuple[ca.Function, Path | None]] = BuildCache(16)


class PlantIntegrator:
    """x(t + dt) for a ramped thrust command; one Function per grid, built once."""

    def __init__(
        self,
        plant: PlantModel,
        max_step_s: float = 0.02,
        compiled: bool = False,
        cache_key: str | None = None,
    ):
        if not max_step_s > 0:
            raise ValueError(f"max_step_s must be positive, got {max_step_s}")
        if plant.theta_size and plant.theta is None:
            raise ValueError("a parametric plant needs its truth bound (`plant.with_truth`)")
        self.plant = plant
        self.max_step_s = max_step_s
        self.compiled = compiled
        self.cache_key = cache_key  # names the plant: its grids are then kept per process
        self._grids: dict[tuple[int, int], BufferedCall] = {}
        self._libraries: list[Path] = []

    def steps_per_output(self, dt: float, outputs: int) -> int:
        """RK4 steps per output interval of a period dt [s] split into `outputs`."""
        return max(1, math.ceil(dt / outputs / self.max_step_s - 1e-9))

    def grid_function(self, dt: float, outputs: int) -> ca.Function:
        """The Function (x0, p = [T_start; T_end; current; dt], then a parametric plant's
        theta and the plant's fault input for a plant with them) -> xf (n x outputs) that
        `advance_grid` calls for this period and grid."""
        return self._grid(self.steps_per_output(dt, outputs), outputs).function

    def _grid(self, steps: int, outputs: int) -> BufferedCall:
        key = (steps, outputs)
        if key not in self._grids:
            if self.cache_key is None:
                function, library = self._function(steps, outputs)
            else:
                name = repr((self.cache_key, self.max_step_s, self.compiled, str(build_root())))
                function, library = _GRIDS.get(
                    f"{name} {steps}x{outputs}", lambda: self._function(steps, outputs)
                )
            if library is not None:
                self._libraries.append(library)
            self._grids[key] = BufferedCall(function)  # this integrator's own buffers
        return self._grids[key]

    def _function(self, steps: int, outputs: int) -> tuple[ca.Function, Path | None]:
        """The grid's Function, compiled (with its library) when asked and possible."""
        function = self._build(steps, outputs)
        if self.compiled:
            try:
                return compiled_function(function)
            except CodegenError:
                if compiler_available():
                    raise
                # no compiler and nothing cached: the same graph in the VM
        return function, None

    def _build(self, steps: int, outputs: int) -> ca.Function:
        plant = self.plant
        n, k, f = plant.n_states, plant.n_thrusters, plant.fault_size
        h = 0 if plant.theta is None else plant.theta_size
        size = 2 * k + 4 + h + f
        xs = ca.SX.sym("x", n + 1)  # the state and the normalised time s in [0, 1]
        p = ca.SX.sym("p", size)  # T_start, T_end, current, dt[, theta][, fault]
        t_start, t_end, current, dt = p[:k], p[k : 2 * k], p[2 * k : 2 * k + 3], p[2 * k + 3]
        thrust = t_start + xs[-1] * (t_end - t_start)
        truth = (p[2 * k + 4 : 2 * k + 4 + h],) if h else ()
        faults = (p[2 * k + 4 + h :],) if f else ()  # held over the period
        rhs_function = plant.rhs if plant.theta is None else plant.parametric_rhs
        rhs = ca.vertcat(dt * rhs_function(xs[:n], thrust, current, *truth, *faults), 1.0)
        step = ca.simpleRK(ca.Function("plant_rhs", [xs, p], [rhs]), steps, 4)
        x0, pm = ca.MX.sym("x0", n), ca.MX.sym("p", size)
        state, grid = ca.vertcat(x0, 0.0), []
        for _ in range(outputs):
            state = step(state, pm, 1.0 / outputs)
            grid.append(state[:n])
        name = f"plant_grid_{steps}x{outputs}"
        return ca.Function(name, [x0, pm], [ca.horzcat(*grid)], ["x0", "p"], ["xf"]).expand()

    def libraries(self) -> list[Path]:
        """The compiled libraries of the grids built so far (for shipping to workers)."""
        return list(self._libraries)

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
        fault: np.ndarray | None = None,
    ) -> np.ndarray:
        """States at t + dt k / outputs, k = 1..outputs (n x outputs), in one call; `fault`
        is the fault input held over the period (`model.plant`), for a plant with one."""
        parts = [thrust_start, thrust_end, current_ned, [dt]]
        if self.plant.theta is not None:
            parts.append(self.plant.theta)
        p = np.concatenate(parts if fault is None else [*parts, fault])
        xf = self._grid(self.steps_per_output(dt, outputs), outputs)(x0=x, p=p)["xf"]
        return xf.reshape((self.plant.n_states, outputs), order="F").copy()
