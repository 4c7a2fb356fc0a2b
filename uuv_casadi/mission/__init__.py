"""Mission logic: the segmented docking strategy's state machine."""

from uuv_casadi.mission.state_machine import (
    TERMINAL_STAGES,
    MissionConfig,
    MissionEvent,
    MissionObservation,
    MissionStateMachine,
    Setpoint,
    Stage,
)

__all__ = [
    "TERMINAL_STAGES",
    "MissionConfig",
    "MissionEvent",
    "MissionObservation",
    "MissionStateMachine",
    "Setpoint",
    "Stage",
]
