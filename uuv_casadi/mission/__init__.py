"""Mission logic: the docking state machine, its observation, the horizon reference and
the docking geometry."""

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
