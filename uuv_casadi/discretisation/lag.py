"""The thrusters' lag over one control period, for the controller's own lag estimate."""

from __future__ import annotations

import numpy as np

from uuv_casadi.discretisation.hold import Hold, Method, discretise
from uuv_casadi.model.params import RpmLag
from uuv_casadi.model.thrusters import lag_state_space


def lag_discrete(lag: RpmLag, dt: float, hold: Hold) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation of one lag channel [y, y_dot] over dt [s]:
    x+ = A x + b0 u_k + b1 u_k+1 (b1 = 0 for ZOH)."""
    a, b, _ = lag_state_space(lag)
    d = discretise(a, b, dt, hold, Method.EXACT)
    return d.A, d.B0[:, 0], d.B1[:, 0]
