"""The vehicle's software besides its controller: what it makes of its sensors, and what
it decides on them.

Own navigation and the guidance fixes go into the mother-ship tracker (`SensorTick` by
`SensorTick`), DVL measurements into the current estimate, and the mission state machine
decides on the estimated geometry (contact, which is physical, is given: the truth in a
simulation, the contact switch or a recorded rod tip on a vehicle). The simulation and
`uuv-casadi replay` run this one class, so a recorded run fed back through it makes the
same estimates and the same decisions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from uuv_casadi.controller.interface import Reference, StepSpec
from uuv_casadi.guidance.current_estimator import CurrentEstimator
from uuv_casadi.guidance.mothership_tracker import MothershipTracker
from uuv_casadi.guidance.pose_filter import EstimatorConfig, FixSource
from uuv_casadi.guidance.sensor_suite import FixReading, SensorTick
from uuv_casadi.mission.observation import observe
from uuv_casadi.mission.reference import HorizonReference
from uuv_casadi.mission.state_machine import (
    MissionConfig,
    MissionObservation,
    MissionStateMachine,
    Stage,
    blind_observation,
)
from uuv_casadi.model.layout import NAVIGATION
from uuv_casadi.model.mothership import MothershipParams
from uuv_casadi.model.params import VehicleParams


class Onboard:
    """Tracker, current estimate, mission logic and horizon reference of one vehicle.

    navigation_sigma_m: own navigation's position noise [x, y, z] (m), added to each fix's
    when the estimator's config says so; current: the DVL current estimate (None: the
    controller is told no current)."""

    def __init__(
        self,
        vehicle: VehicleParams,
        mothership: MothershipParams,
        mission: MissionConfig,
        estimator: EstimatorConfig,
        navigation_sigma_m: np.ndarray,
        current: CurrentEstimator | None = None,
    ) -> None:
        self.vehicle, self.mothership, self.mission = vehicle, mothership, mission
        self.tracker = MothershipTracker(estimator)
        self.machine = MissionStateMachine(mission)
        self.reference = HorizonReference(vehicle, mothership, mission)
        self.current = current
        self.navigation_sigma_m = navigation_sigma_m
        self.own = np.full(NAVIGATION.size, np.nan)  # own navigation [eta; nu], latest
        self.navigation_bad_since: float | None = None  # own navigation non-finite since [s]
        self.last_observation: MissionObservation | None = None

    def start(self, navigation: np.ndarray) -> None:
        """Own navigation [eta; nu] at the start, before the first sensor tick (the
        tracker's history begins with the first tick)."""
        self.own = navigation

    def sense(self, tick: SensorTick) -> list[bool]:
        """Take one instant's navigation and fuse its fixes in order; per fix, whether the
        estimator used it."""
        self.own = tick.navigation
        self.tracker.record_navigation(tick.t, tick.navigation[NAVIGATION.eta])
        return self.fuse(tick.fixes)

    def fuse(self, fixes: Sequence[FixReading]) -> list[bool]:
        """Fuse fixes with the latest own navigation; per fix, whether it was used."""
        own_eta = self.own[NAVIGATION.eta]
        return [self._fuse(reading, own_eta) for reading in fixes]

    def _fuse(self, reading: FixReading, own_eta: np.ndarray) -> bool:
        fix, sigma, nav_sigma = reading.fix, reading.sigma_m, self.navigation_sigma_m
        if fix.source is FixSource.USBL:
            return self.tracker.fuse_usbl(fix, sigma, own_eta, fix.ship_heading, nav_sigma)
        return self.tracker.fuse_optical(fix, sigma, own_eta, nav_sigma)

    def measure_current(self, measured: np.ndarray, dt: float) -> None:
        """One DVL current measurement [m/s, NED], dt [s] after the last."""
        if self.current is not None:
            self.current.update(measured, dt)

    def decide(self, t: float, rod_tip: np.ndarray, solver_fault_s: float) -> Stage:
        """The mission logic's step at t [s] on the estimated geometry; rod_tip: the rod tip
        relative to the fork mouth ([forward, starboard, down] m, NaN: no contact known);
        solver_fault_s: how long the controller has failed in a row [s].

        Without finite own navigation the last good observation stands in (its geometry is
        stale), carrying how long navigation has been bad, so the logic can fail on it."""
        machine, tracker = self.machine, self.tracker
        nav_ok = bool(np.isfinite(self.own).all())
        if nav_ok:
            self.navigation_bad_since = None
        elif self.navigation_bad_since is None:
            self.navigation_bad_since = t
        faults = {
            "navigation_fault_s": 0.0 if nav_ok else t - self.navigation_bad_since,
            "solver_fault_s": solver_fault_s,
        }
        faulty = any(v > 0 for v in faults.values())
        if tracker.initialised and nav_ok:
            obs = observe(
                t, self.own[NAVIGATION.eta], tracker, rod_tip, self.vehicle, self.mothership,
                self.mission,
            )  # fmt: skip
            self.last_observation = obs
            return machine.update(t, dataclasses.replace(obs, **faults) if faulty else obs)
        if tracker.initialised and self.last_observation is not None:
            stale = dataclasses.replace(
                self.last_observation, time_since_fix_s=tracker.time_since_fix(t), **faults
            )
            return machine.update(t, stale)
        if faulty:
            return machine.update(t, dataclasses.replace(blind_observation(t), **faults))
        if t >= self.mission.acquire_after_s:  # no fix yet: go and find one
            return machine.acquire(t)
        return machine.stage

    def plan(self, t: float, spec: StepSpec) -> tuple[Reference, np.ndarray | None]:
        """The controller's reference on `spec`'s grid from t [s], and the predicted mother
        ship at t + dt (None without guidance): `HorizonReference.build`."""
        return self.reference.build(
            t, spec, self.machine.setpoint, self.own[NAVIGATION.eta], self.tracker
        )
