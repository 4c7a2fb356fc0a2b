"""The scenario file (``configs/*.yaml``): its sections as typed settings, loaded once.

`settings` holds the sections and `load_scenario`; `sampling` the ``campaign:`` section
(what a Monte Carlo campaign varies).
"""

from uuv_casadi.scenario.settings import (
    ControllerSettings,
    InitialPose,
    Scenario,
    ScenarioFile,
    SensorSettings,
    SimulationSettings,
    load_scenario,
    with_qp_solver,
)

__all__ = [
    "ControllerSettings",
    "InitialPose",
    "Scenario",
    "ScenarioFile",
    "SensorSettings",
    "SimulationSettings",
    "load_scenario",
    "with_qp_solver",
]
