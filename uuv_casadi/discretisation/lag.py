"""The thrusters' lag over one control period, for the controller's own lag estimate
(`formulation.command_rule.phase_lags` applies it to each phase's period and hold)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uuv_casadi.discretisation.hold import Hold, Method, discretise
from uuv_casadi.model.params import RpmLag
from uuv_casadi.model.thrusters import lag_state_space


@dataclass(frozen=True)
class DiscreteLag:
    """One lag channel [y, y_dot] (a first-order lag: [y, unused]) over one control period dt:
    x+ = a x + b0 u_k + b1 u_k+1 (a 2 x 2; b0, b1 of 2; b1 = 0 for ZOH).

    Each commanded generalised force [N, N m] has its own channel with the same
    matrices; y is in the force's unit, y_dot in its unit per second."""

    a: np.ndarray
    b0: np.ndarray
    b1: np.ndarray

    @classmethod
    def none(cls) -> DiscreteLag:
        """No lag modelled: the estimate is never advanced (identity, no input)."""
        return cls(np.eye(2), np.zeros(2), np.zeros(2))

    def advance(self, state: np.ndarray, u_k: np.ndarray, u_next: np.ndarray) -> np.ndarray:
        """x+ for every channel: `state` 2 x n ([y; y_dot] per column), `u_k` and `u_next`
        of n (the input at the period's start and end); returns 2 x n."""
        return self.a @ state + self.b0[:, None] * u_k + self.b1[:, None] * u_next


def lag_discrete(lag: RpmLag, dt: float, hold: Hold) -> DiscreteLag:
    """Exact discretisation of one lag channel [y, y_dot] over dt [s] (see `DiscreteLag`).

    Second order: the augmented matrix exponential (`discretisation.hold`). First order
    (`model.thrusters.lag_state_space`: the second state unused), in closed form with
    a = exp(-dt/tau) and g = (1 - a) tau/dt: ZOH y+ = a y + gain (1 - a) u_k; FOH
    y+ = a y + gain (g - a) u_k + gain (1 - g) u_k+1; the unused state decays by a and
    no input reaches it."""
    if lag.order == 1:
        return _first_order(lag.gain, lag.time_constant_s, dt, hold)
    a, b, _ = lag_state_space(lag)
    d = discretise(a, b, dt, hold, Method.EXACT)
    return DiscreteLag(np.asarray(d.A), np.asarray(d.B0)[:, 0], np.asarray(d.B1)[:, 0])


def _first_order(gain: float, tau: float, dt: float, hold: Hold) -> DiscreteLag:
    """`lag_discrete` of gain / (tau s + 1) over dt [s] (its docstring's closed form)."""
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    decay = math.exp(-dt / tau)
    rise = -math.expm1(-dt / tau)  # 1 - a without cancellation
    if hold is Hold.ZOH:
        b0, b1 = gain * rise, 0.0
    else:
        g = rise * tau / dt
        b0, b1 = gain * (g - decay), gain * (1.0 - g)
    return DiscreteLag(np.diag([decay, decay]), np.array([b0, 0.0]), np.array([b1, 0.0]))
