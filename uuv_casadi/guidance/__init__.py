"""Guidance: simulated USBL / optical / navigation sensors and the relative-pose estimator."""

from uuv_casadi.guidance.estimator import EstimatorConfig, RelativePoseEstimator
from uuv_casadi.guidance.sensors import (
    NavConfig,
    NavigationSensor,
    OpticalConfig,
    OpticalSensor,
    RelativeFix,
    UsblConfig,
    UsblSensor,
    body_point_earth,
    rotation_matrix,
    wrap_angle,
)

__all__ = [
    "EstimatorConfig",
    "NavConfig",
    "NavigationSensor",
    "OpticalConfig",
    "OpticalSensor",
    "RelativeFix",
    "RelativePoseEstimator",
    "UsblConfig",
    "UsblSensor",
    "body_point_earth",
    "rotation_matrix",
    "wrap_angle",
]
