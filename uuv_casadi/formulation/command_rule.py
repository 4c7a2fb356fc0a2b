"""What the controller runs with besides its phases' step Functions, stated once for the
Python controller (`controller.mpc.MpcController`) and the C runtime's generated
configuration (`codegen.controller_export`), so the two cannot disagree: the failure rule's
limit, the thrust limits a command is held to, and each phase's discrete lag.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from uuv_casadi.discretisation.lag import DiscreteLag, lag_discrete
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE, PhaseSolver
from uuv_casadi.model.params import RpmLag

#: Failed solves in a row after which the command is zero force; 0: never. The default of
#: `MpcController` and the value the C runtime's generated configuration is written with.
MAX_CONSECUTIVE_FAILURES = 0


@dataclass(frozen=True)
class ThrustLimits:
    """The thrusters' limits on a command tau [N, N m]: each thruster force T = pinv tau
    within [lower, upper] [N] (per thruster, lower <= 0 <= upper: the formulation's
    `StepProblem.thrust_lower_N`/`thrust_upper_N`), with `tolerance` [N] of slack
    (`RESIDUAL_TOLERANCE`, the answers' own). The C runtime's configuration is written
    from the same values."""

    allocation_pinv: np.ndarray  # T = pinv tau (n_thrusters x n_inputs)
    lower: np.ndarray
    upper: np.ndarray
    tolerance: float = RESIDUAL_TOLERANCE

    @classmethod
    def of(cls, solvers: Mapping[Phase, PhaseSolver]) -> ThrustLimits:
        """The limits every phase was formulated with (they must agree)."""
        problems = [s.problem for s in solvers.values()]
        first = problems[0]
        for other in problems[1:]:
            for name in ("allocation_pinv", "thrust_lower_N", "thrust_upper_N"):
                if not np.array_equal(getattr(other, name), getattr(first, name)):
                    raise ValueError(f"the phases were formulated with different {name}")
        return cls(
            np.asarray(first.allocation_pinv, dtype=float),
            np.asarray(first.thrust_lower_N, dtype=float),
            np.asarray(first.thrust_upper_N, dtype=float),
        )

    def within(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """`tau` and False when no thruster force is beyond its limit by more than the
        tolerance; else True and `tau` scaled by the largest factor that brings every such
        force to its limit, or zero force if one of them is not finite (a NaN force counts
        as within: comparisons with NaN fail): rule 3 of `MpcController`, as
        `uuv_controller.c`'s within_thrust_limits applies it."""
        with np.errstate(invalid="ignore"):  # inf * 0: a NaN force, as in C
            thrust = self.allocation_pinv @ tau
        above = thrust > self.upper + self.tolerance
        below = ~above & (thrust < self.lower - self.tolerance)
        over = above | below
        if not over.any():
            return tau, False
        if not np.isfinite(thrust[over]).all():
            return np.zeros_like(tau), True
        scale = float(np.min(np.where(above, self.upper, self.lower)[over] / thrust[over]))
        return tau * scale, True


def phase_lags(
    lag: RpmLag | None, solvers: Mapping[Phase, PhaseSolver]
) -> dict[Phase, DiscreteLag]:
    """Each phase's discrete lag over its own period and hold (`lag_discrete`: exact for
    either order, a first-order lag's a = exp(-dt/tau)); `DiscreteLag.none()` for every
    phase when `lag` is None (a controller without the lag in its state)."""
    if lag is None:
        return {phase: DiscreteLag.none() for phase in solvers}
    return {
        phase: lag_discrete(lag, solver.spec.dt, solver.spec.hold)
        for phase, solver in solvers.items()
    }
