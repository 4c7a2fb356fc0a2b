"""The scenario file (``configs/*.yaml``): which vehicle, which mother ship, which MPC.

Paths inside a scenario are relative to the scenario file. Loaded and validated once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from uuv_casadi.config import from_mapping, load_yaml
from uuv_casadi.formulation.phase import MpcConfig, QpSolver
from uuv_casadi.model.mothership import MothershipParams, load_mothership
from uuv_casadi.model.params import VehicleParams, load_vehicle


@dataclass(frozen=True)
class ScenarioFile:
    """The raw scenario mapping, typed."""

    vehicle: str
    mothership: str
    mpc: MpcConfig


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario: the file's settings plus the parameter files it names."""

    path: Path
    settings: ScenarioFile
    vehicle: VehicleParams
    mothership: MothershipParams
    vehicle_path: Path
    mothership_path: Path

    @property
    def mpc(self) -> MpcConfig:
        return self.settings.mpc


def with_qp_solver(scenario: Scenario, solver: QpSolver) -> Scenario:
    """The same scenario with every MPC phase using `solver`."""
    phases = {
        name: dataclasses.replace(spec, solver=solver) for name, spec in scenario.mpc.phases.items()
    }
    mpc = dataclasses.replace(scenario.mpc, phases=phases)
    return dataclasses.replace(scenario, settings=dataclasses.replace(scenario.settings, mpc=mpc))


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario YAML and the vehicle / mother-ship files it refers to."""
    path = Path(path)
    settings = from_mapping(ScenarioFile, load_yaml(path), str(path))
    vehicle_path = (path.parent / settings.vehicle).resolve()
    mothership_path = (path.parent / settings.mothership).resolve()
    return Scenario(
        path=path,
        settings=settings,
        vehicle=load_vehicle(vehicle_path),
        mothership=load_mothership(mothership_path),
        vehicle_path=vehicle_path,
        mothership_path=mothership_path,
    )
