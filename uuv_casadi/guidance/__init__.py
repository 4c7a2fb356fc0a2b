"""Guidance: simulated USBL / optical / navigation sensors, the pose filter, the
earth-frame mother-ship tracker and the DVL current estimate."""

from uuv_casadi.guidance.current_estimator import CurrentEstimator, CurrentSensor
from uuv_casadi.guidance.mothership_tracker import MothershipTracker
from uuv_casadi.guidance.pose_filter import EstimatorConfig, FixSource, PoseFilter, PositionFix
from uuv_casadi.guidance.sensors import (
    NavConfig,
    NavigationSensor,
    OpticalConfig,
    OpticalSensor,
    RelativeFix,
    UsblConfig,
    UsblSensor,
)

__all__ = [
    "CurrentEstimator",
    "CurrentSensor",
    "EstimatorConfig",
    "FixSource",
    "MothershipTracker",
    "NavConfig",
    "NavigationSensor",
    "OpticalConfig",
    "OpticalSensor",
    "PoseFilter",
    "PositionFix",
    "RelativeFix",
    "UsblConfig",
    "UsblSensor",
]
