"""Zero- and first-order-hold discretisation, exact or as the paper's truncated series.

Every method returns a `DiscreteModel` in one common form,

    x[k+1] = A x[k] + B0 u[k] + B1 u[k+1],

with B1 = 0 for ZOH. For FOH (input linear between samples) and the matrix exponential
exp([[A, B, 0], [0, 0, I/dt], [0, 0, 0]] dt) whose top block row is [Phi, Gamma1, Gamma2]:
A = Phi, B0 = Gamma1 - Gamma2, B1 = Gamma2.

scipy.signal.cont2discrete(..., method='foh') uses the state xi[k] = x[k] - Gamma2 u[k],
so its (Ad, Bd, Cd, Dd) = (Phi, Gamma1 - Gamma2 + Phi Gamma2, C, D + C Gamma2).

*exact*: the top block row of that exponential. Numeric matrices here: CasADi's
fixed-step RK4 integrator of Y' = Y M, Y(0) = [I 0 0], with n substeps picked from the
norm (error ~ ||M dt||^5 / (120 n^4) < 1e-13). A scheduled model A(p), B(p) (the step's
code) goes through `discretisation.split_exponential`: the lag's part once, the rigid
body's by Pade scaling and squaring, squarings fixed from the scheduling range.
*series* (docs/paper.md §6): ZOH A = I + dt A, B0 = dt B (one-step error O(dt^2)); FOH
A = I + dt A + (dt A)^2/2, B0 + B1 = dt B + dt^2 A B / 2, B1 = dt B / 2 (one-step error
O(dt^3) for inputs that vary smoothly, u[k+1] - u[k] = O(dt)).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import casadi as ca
import numpy as np


class Hold(str, Enum):
    """How the input moves between samples: held (ZOH) or ramped linearly (FOH)."""

    ZOH = "zoh"
    FOH = "foh"


class Method(str, Enum):
    """EXACT: the augmented matrix exponential; SERIES: the paper's truncated series."""

    EXACT = "exact"
    SERIES = "series"


@dataclass(frozen=True)
class DiscreteModel:
    """x[k+1] = A x[k] + B0 u[k] + B1 u[k+1] (B1 = 0 for ZOH); CasADi or numpy matrices."""

    A: Any
    B0: Any
    B1: Any
    hold: Hold
    dt: float


def discretise(a_cont, b_cont, dt: float, hold: Hold, method: Method) -> DiscreteModel:
    """Discretise x_dot = A x + B u with step dt [s] (A, B: DM/numpy; SX/MX for the
    series; a symbolic exact one is `split_exponential.split_exact`, which needs the
    scheduling range)."""
    if not isinstance(hold, Hold) or not isinstance(method, Method):
        raise TypeError(f"expected a Hold and a Method, got {hold!r} and {method!r}")
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    numeric = isinstance(a_cont, np.ndarray | ca.DM) and isinstance(b_cont, np.ndarray | ca.DM)
    a = ca.DM(a_cont) if numeric else a_cont
    b = ca.DM(b_cont) if numeric else b_cont
    if method is Method.SERIES:
        result = _series(a, b, dt, hold)
    elif numeric:
        norm = float(np.abs(np.asarray(a)).sum(axis=1).max()) * dt + 1.0
        result = _exact(a, b, dt, hold, max(8, 2 ** math.ceil(math.log2(norm * 400))))
    else:
        raise TypeError("a symbolic exact discretisation is split_exponential.split_exact")
    if numeric:
        result = DiscreteModel(
            *(np.asarray(ca.DM(m)) for m in (result.A, result.B0, result.B1)), hold, dt
        )
    return result


def _series(a, b, dt: float, hold: Hold) -> DiscreteModel:
    n, m = a.shape[0], b.shape[1]
    eye = ca.DM.eye(n)
    if hold is Hold.ZOH:
        return DiscreteModel(eye + dt * a, dt * b, ca.DM(n, m), hold, dt)
    ab = ca.mtimes(a, b)
    b1 = dt * b / 2
    b_total = dt * b + dt**2 * ab / 2
    return DiscreteModel(eye + dt * a + dt**2 * ca.mtimes(a, a) / 2, b_total - b1, b1, hold, dt)


def _exact(a, b, dt: float, hold: Hold, substeps: int) -> DiscreteModel:
    n, m = a.shape[0], b.shape[1]
    propagate = _top_row_exponential(n, m, hold, substeps)
    top = propagate(a, b, dt)
    phi, gamma1 = top[:, :n], top[:, n : n + m]
    if hold is Hold.ZOH:
        return DiscreteModel(phi, gamma1, ca.DM(n, m), hold, dt)
    gamma2 = top[:, n + m :]
    return DiscreteModel(phi, gamma1 - gamma2, gamma2, hold, dt)


@functools.lru_cache(maxsize=32)
def _top_row_exponential(n: int, m: int, hold: Hold, substeps: int) -> ca.Function:
    """(A, B, dt) -> top block row of exp(M dt), by RK4 on Y' = Y M over [0, 1] (time scaled)."""
    a = ca.MX.sym("A", n, n)
    b = ca.MX.sym("B", n, m)
    dt = ca.MX.sym("dt")
    width = n + m if hold is Hold.ZOH else n + 2 * m
    big = ca.MX.zeros(width, width)
    big[:n, :n] = a * dt
    big[:n, n : n + m] = b * dt
    if hold is Hold.FOH:
        big[n : n + m, n + m :] = ca.MX.eye(m)  # (I/dt) * dt
    y = ca.MX.sym("Y", n * width)
    ode = ca.vec(ca.mtimes(ca.reshape(y, n, width), ca.reshape(ca.vec(big), width, width)))
    y0 = ca.vec(ca.horzcat(ca.DM.eye(n), ca.DM.zeros(n, width - n)))
    param = ca.vertcat(ca.vec(a), ca.vec(b), dt)
    a_p = ca.MX.sym("param", param.shape[0])
    ode_p = ca.substitute(ode, param, a_p)
    integ = ca.integrator(
        "hold_expm",
        "rk",
        {"x": y, "p": a_p, "ode": ode_p},
        0.0,
        1.0,
        {"number_of_finite_elements": substeps, "simplify": True},
    )
    top = ca.reshape(integ(x0=y0, p=param)["xf"], n, width)
    return ca.Function("top_row_expm", [a, b, dt], [top])
