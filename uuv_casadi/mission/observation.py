"""What the mission logic sees: the estimated docking geometry, and contact.

Everything the state machine decides on comes from the estimate, except contact (the rod
tip in the fork, the hull hitting the mother ship), which is physical: a simulation reads
it from the truth, a vehicle from its contact switch.
"""

from __future__ import annotations

import numpy as np

from uuv_casadi.guidance.mothership_tracker import MothershipTracker
from uuv_casadi.mission.geometry import rod_tip_relative
from uuv_casadi.mission.state_machine import MissionConfig, MissionObservation
from uuv_casadi.model.layout import ETA
from uuv_casadi.model.mothership import MothershipParams
from uuv_casadi.model.params import VehicleParams


def contact(
    rod_tip_true: np.ndarray, mothership: MothershipParams, config: MissionConfig
) -> tuple[bool, bool]:
    """(rod in the fork, hull collision) from the true rod tip relative to the fork mouth
    ([forward, starboard, down] in the mother ship's level frame, m)."""
    below_mouth = rod_tip_true[2] >= 0.0
    tol = config.success_xy_m
    in_fork = below_mouth and abs(rod_tip_true[0]) < tol and abs(rod_tip_true[1]) < tol
    over_hull = (
        abs(rod_tip_true[0]) < mothership.length_m / 2
        and abs(rod_tip_true[1]) < mothership.diameter_m / 2
    )
    return bool(in_fork), bool(below_mouth and over_hull and not in_fork)


def observe(
    t: float,
    own_eta: np.ndarray,
    tracker: MothershipTracker,
    rod_tip_true: np.ndarray,
    vehicle: VehicleParams,
    mothership: MothershipParams,
    config: MissionConfig,
) -> MissionObservation:
    """The observation at t [s] from the tracked mother ship and own navigation eta."""
    ms_est = tracker.pose_at(t, own_eta[ETA["psi"]])
    rel = rod_tip_relative(own_eta, ms_est, mothership, vehicle)
    in_fork, collision = contact(rod_tip_true, mothership, config)
    return MissionObservation(
        rel_xy_error_m=(float(rel[0]), float(rel[1])),
        rel_height_m=float(-rel[2]),
        ms_vertical_speed_m_s=tracker.vertical_speed(),
        ms_vertical_speed_sigma_m_s=tracker.vertical_speed_sigma(),
        optical_confidence=tracker.optical_confidence(t),
        time_since_fix_s=tracker.time_since_fix(t),
        rod_in_fork=in_fork,
        hull_collision=collision,
    )
