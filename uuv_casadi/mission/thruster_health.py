"""Thruster health onboard: detect a failed unit from its rpm feedback, re-allocate over the
units that remain, and abort when a controlled DOF has lost its authority.

Detector (``controllers.fault_detection``). Per unit, the software propagates the
*nominal* rpm lag (`thrusters.lag_state_space` through `thrusters.lags_rhs`, CasADi's RK4
over the control period) driven by the rpm it commanded: the thrust it sent, saturated at
the unit's limits and mapped to rpm with the nominal map (`thrusters.thrust_to_rpm`), as
the unit does. At each control tick it compares that predicted rpm with the unit's
measured rpm (its rpm feedback) over the window (t - persistence_s, t]:

    P_i = mean |n_pred,i|,   M_i = mean |n_meas,i|,   D_i = |P_i - M_i|,

and declares unit i failed at the first tick (once it has watched a whole window) at
which D_i > threshold x P_i and D_i > n_floor,i, the rpm of min_thrust x T_max,i (T_max,i
the unit's largest |limit|; n_floor = sqrt(min_thrust) x the rpm at T_max): on average the
rotation it was asked for is largely not there (or far more is), by more than a unit
barely used would show. In rpm, because the lag is linear in rpm: a filter keeps the area
under a one-signed command, so a lag slower or faster than the model's moves rpm in time
but hardly changes its mean over a window (in thrust, quadratic in rpm, it would); a
mean over a window, not a per-tick test, because a unit's command crosses zero as the
controller works. The unit is ``dead`` if its measured rpm is below n_floor / 10 at that
tick (a stopped propeller: commanded, not turning), else ``off_nominal`` (stuck, or
turning other than commanded).

Latency: a stopped unit's rpm reads zero at once (`simulation.faults`), so M_i falls from
the fault's first tick t_f on and D_i -> P_i; a unit commanded on average more than
n_floor after t_f is declared at the latest when the window holds only ticks after t_f:
within persistence_s (+ one control period) of t_f, sooner the harder it works. A unit
commanded less than that is not seen (nor does its loss matter yet). A ``degraded`` fault
or any efficiency loss is invisible by construction: the propeller turns at the commanded
rpm, and the rpm is all the software measures. With the plant equal to the model the
prediction is the plant's own lag (the same RK4 over the same input): D is 0 to round-off
and there is no false alarm. A wrong lag shows while the command moves: 1.5 x slower
raises no alarm on the BlueROV2 Heavy's PID start (its most abrupt commands); 3 x slower
does (`plant: lag_time_scale`; a lag that wrong is a fault in all but name).

Re-allocation: the failed unit's column of B is removed (`remaining_allocation`: the
allocation of `thrusters.allocation_of` over the units left, the failed unit's row zero);
the check runs as each period's thrusts go out (after the controller's step at that tick,
`ThrusterHealth.commands`), so the period's thrusts already use it, and the controller,
told at once (`Controller.reconfigure`: the new allocation and limits, the failed unit's
[0, 0]), plans with it from its next step.

Authority: a controlled DOF d is lost when the units left cannot produce a force in d
alone (e_d outside the range of the controlled rows of B over them, `lost_dofs`); the
mission then aborts (`MissionStateMachine.abort`: back off at a held depth, then
``thruster_failure_abort``). Every decision is an event: ``thruster_failed`` (unit,
diagnosis, D / P, the window, the measured rpm), ``reallocated`` (the units left,
whether the controller was told) and ``abort`` (the unit, the DOFs lost).
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from uuv_casadi.config import require
from uuv_casadi.controller.interface import Command
from uuv_casadi.model.layout import DOF_NAMES, StateLayout, rpm_names
from uuv_casadi.model.params import Thrusters, VehicleParams
from uuv_casadi.model.thrusters import (
    allocation_matrix,
    allocation_of,
    control_layout,
    lags_rhs,
    saturate,
    thrust_allocation,
    thrust_to_rpm,
)

_EPS_S = 1e-9  # a persistence this close to its time counts as reached


@dataclass(frozen=True)
class FaultDetectionConfig:
    """``controllers.fault_detection``: enabled (false: no detection, the nominal
    allocation flown whatever happens); threshold: the rpm missing (or extra) on average
    over the window as a fraction of the mean predicted |rpm|, beyond which the unit is
    declared failed (0 < threshold <= 1); min_thrust: the rpm missing must also exceed the
    rpm of this fraction of the unit's largest |thrust limit| (0 < min_thrust <= 1; 1 % of
    a BlueROV2 T200's 51.5 N, 10 % of its rpm range); persistence_s: the window [s]
    (module docstring)."""

    enabled: bool = True
    threshold: float = 0.5
    min_thrust: float = 0.01
    persistence_s: float = 1.0

    def __post_init__(self) -> None:
        require(
            0 < self.threshold <= 1,
            "threshold",
            f"expected a fraction of the predicted rpm in (0, 1], got {self.threshold}",
        )
        require(
            0 < self.min_thrust <= 1,
            "min_thrust",
            f"expected a fraction of the thrust limit in (0, 1], got {self.min_thrust}",
        )
        require(
            0 < self.persistence_s <= 60 and math.isfinite(self.persistence_s),
            "persistence_s",
            f"expected a time in (0, 60] s, got {self.persistence_s}",
        )


def remaining_allocation(vehicle: VehicleParams, alive: Sequence[bool]) -> np.ndarray:
    """P (n_thrusters x n_controlled) over the units with `alive` True: the vehicle's
    allocation rule (`thrusters.allocation_of`) with the others' columns of B zero, their
    rows of P exactly zero."""
    alive = np.asarray(alive, dtype=bool)
    b = allocation_matrix(vehicle.thrusters)
    b[:, ~alive] = 0.0
    pinv = allocation_of(b, control_layout(vehicle))
    pinv[~alive] = 0.0
    return pinv


def lost_dofs(vehicle: VehicleParams, alive: Sequence[bool]) -> tuple[str, ...]:
    """The controlled DOFs (names, in order) the units with `alive` True cannot produce on
    their own: e_d not in the range of the controlled rows of B over those units."""
    layout = control_layout(vehicle)
    b = allocation_matrix(vehicle.thrusters)[list(layout.controlled)][:, np.asarray(alive, bool)]
    rank = np.linalg.matrix_rank(b) if b.size else 0
    lost = []
    for row, dof in enumerate(layout.controlled):
        e = np.zeros((len(layout.controlled), 1))
        e[row] = 1.0
        if np.linalg.matrix_rank(np.hstack([b, e])) > rank:
            lost.append(DOF_NAMES[dof])
    return tuple(lost)


class ThrusterHealth:
    """The allocation flown, the detector, the re-allocation and the authority check of one
    run (module docstring): `commands` once per control period. `layout`: the plant
    state's (its rpm states are the rpm feedback); step_s: the RK4 step of the prediction
    [s] (the plant's, so that it is the plant's own lag without faults). Disabled, it only
    allocates (`pinv`, the vehicle's `thrust_allocation`)."""

    def __init__(
        self,
        config: FaultDetectionConfig,
        vehicle: VehicleParams,
        layout: StateLayout,
        step_s: float,
    ) -> None:
        thr = vehicle.thrusters
        self.config, self.vehicle, self.step_s = config, vehicle, step_s
        self.pinv = thrust_allocation(vehicle)  # the allocation flown (n_thrusters x inputs)
        self.names = [unit.name for unit in thr.units]
        n = len(self.names)
        self.lower, self.upper = np.array(thr.lower_N, float), np.array(thr.upper_N, float)
        self.limit = np.maximum(np.abs(self.lower), np.abs(self.upper))
        rpm, rate = rpm_names(n)
        self._lag_index = np.array(layout.index((*rpm, *rate)))
        self.alive = np.ones(n, dtype=bool)
        self._window: deque[tuple[float, np.ndarray]] = deque()  # (t, |rpm| [pred.; meas.])
        self._window_sum = np.zeros((2, n))  # the window's |rpm| summed [rpm]
        self._first: float | None = None  # the first tick watched [s]
        self._state: np.ndarray | None = None  # predicted [rpm (n); rpm rate (n)]
        floor = ca.DM(config.min_thrust * self.limit)
        self.floor_rpm = np.abs(np.array(thrust_to_rpm(thr, floor)).ravel())  # [rpm]

    def commands(
        self, t: float, x: np.ndarray, command: Command, controller: object, machine: object
    ) -> tuple[np.ndarray, np.ndarray]:
        """The thrusts [N] the software sends over `command`'s period from control tick t
        [s] (at its start and end: pinv @ tau), given the plant state x there: first the
        check (`check`, which may re-allocate), then the prediction advanced with them."""
        pinv = self.check(t, x, controller, machine)
        start, end = pinv @ command.tau_start, pinv @ command.tau_end
        self.sent(start, end, command.dt)
        return start, end

    def check(self, t: float, x: np.ndarray, controller: object, machine: object) -> np.ndarray:
        """The allocation to fly from control tick t [s] on, given the plant state x (the
        rpm feedback is its rpm states); declares, re-allocates and aborts as due."""
        if not self.config.enabled:
            return self.pinv
        measured = np.asarray(x)[self._lag_index]
        if self._state is None:  # the first tick: the prediction starts from the feedback
            self._state, self._first = measured.copy(), t
            return self.pinv
        n, cfg = len(self.names), self.config
        rpm = np.abs(np.stack([self._state[:n], measured[:n]]))  # [predicted; measured]
        self._window.append((t, rpm))
        self._window_sum += rpm
        while self._window[0][0] <= t - cfg.persistence_s + _EPS_S:
            self._window_sum -= self._window.popleft()[1]
        assert self._first is not None
        if t - self._first < cfg.persistence_s - _EPS_S:  # not a whole window watched yet
            return self.pinv
        means = self._window_sum / len(self._window)  # [P; M] [rpm]
        missing = np.abs(means[0] - means[1])  # the rpm missing (or extra) on average
        failed = (missing > cfg.threshold * means[0]) & (missing > self.floor_rpm)
        for unit in np.flatnonzero(self.alive & failed):
            share = float(missing[unit] / means[0][unit])
            self._declare(t, int(unit), share, rpm[1], controller, machine)
        return self.pinv

    def _declare(
        self,
        t: float,
        unit: int,
        share: float,
        measured_rpm: np.ndarray,
        controller: object,
        machine: object,
    ) -> None:
        dead = measured_rpm[unit] < 0.1 * self.floor_rpm[unit]
        self.alive[unit] = False
        machine.note(  # type: ignore[attr-defined]
            t, "thruster_failed", unit=self.names[unit],
            diagnosis="dead" if dead else "off_nominal", residual_share=float(share),
            window_s=self.config.persistence_s, measured_rpm=float(measured_rpm[unit]),
        )  # fmt: skip
        self.pinv = remaining_allocation(self.vehicle, self.alive)
        lower = np.where(self.alive, self.lower, 0.0)
        upper = np.where(self.alive, self.upper, 0.0)
        reconfigure = getattr(controller, "reconfigure", None)
        if reconfigure is not None:
            reconfigure(self.pinv, lower, upper)
        left = [name for name, ok in zip(self.names, self.alive, strict=True) if ok]
        machine.note(  # type: ignore[attr-defined]
            t, "reallocated", units=left, controller_told=reconfigure is not None
        )
        lost = lost_dofs(self.vehicle, self.alive)
        if lost:
            machine.abort(  # type: ignore[attr-defined]
                t, "thruster_failure", unit=self.names[unit], lost_dofs=list(lost)
            )

    def sent(self, start: np.ndarray, end: np.ndarray, dt: float) -> None:
        """The thrusts [N] the software commanded over the period dt [s] (ramping start ->
        end): the prediction advances with them."""
        if not self.config.enabled or self._state is None:
            return
        steps = max(1, math.ceil(dt / self.step_s - 1e-9))
        predict = nominal_lags(self.vehicle.thrusters, steps)
        out = predict(self._state, np.concatenate([start, end, [dt]]))
        self._state = np.asarray(out).ravel()


@functools.lru_cache(maxsize=32)
def nominal_lags(thr: Thrusters, steps: int) -> ca.Function:
    """The nominal lags of `thr` over one period as one Function (state, [T_start; T_end;
    dt]) -> state: the plant's lag (`thrusters.lags_rhs`) driven by the saturated
    command mapped to rpm, CasADi's RK4 in `steps` steps (the module docstring's
    prediction). Built once per thruster set and step count, shared by every run."""
    n = len(thr.units)
    lower, upper = ca.DM(thr.lower_N), ca.DM(thr.upper_N)
    xs = ca.SX.sym("x", 2 * n + 1)  # [rpm; rpm rate; s], s the period's share in [0, 1]
    p = ca.SX.sym("p", 2 * n + 1)
    command = p[:n] + xs[-1] * (p[n : 2 * n] - p[:n])
    rpm_cmd = thrust_to_rpm(thr, saturate(command, lower, upper))
    rates, accels = lags_rhs(thr.lags, xs[:n], xs[n : 2 * n], rpm_cmd)
    rhs = ca.vertcat(p[-1] * ca.vertcat(rates, accels), 1.0)  # d/ds, s = t / dt
    step = ca.simpleRK(ca.Function("lags", [xs, p], [rhs]), steps, 4)
    state, params = ca.SX.sym("state", 2 * n), ca.SX.sym("params", 2 * n + 1)
    final = step(ca.vertcat(state, 0.0), params, 1.0)
    return ca.Function("predicted_lags", [state, params], [final[: 2 * n]])
