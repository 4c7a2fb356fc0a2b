"""Shared fixtures: the shipped parameter files, loaded once."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from uuv_casadi.formulation.solvers import build_phase_solvers
from uuv_casadi.model.mothership import load_mothership
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
VEHICLE_FILE = ROOT / "models" / "han2025_uuv.yaml"
MOTHERSHIP_FILE = ROOT / "models" / "mothership.yaml"
PAPER = ROOT / "configs" / "paper_docking.yaml"


def scenario_variant(tmp_path: Path, edit) -> Path:
    """A copy of the paper scenario edited by `edit(data)`, with absolute model paths."""
    data = yaml.safe_load(PAPER.read_text())
    edit(data)
    data["vehicle"] = str(VEHICLE_FILE)
    data["mothership"] = str(MOTHERSHIP_FILE)
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="session")
def vehicle() -> VehicleParams:
    return load_vehicle(VEHICLE_FILE)


@pytest.fixture(scope="session")
def mothership():
    return load_mothership(MOTHERSHIP_FILE)


@pytest.fixture(scope="session")
def scenario():
    return load_scenario(PAPER)


@pytest.fixture(scope="session")
def qp_solvers(scenario):
    return build_phase_solvers(scenario.vehicle, scenario.mpc)
