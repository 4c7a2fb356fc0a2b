"""Shared fixtures: the shipped parameter files, loaded once."""

from __future__ import annotations

from pathlib import Path

import pytest

from uuv_casadi.model.mothership import load_mothership
from uuv_casadi.model.params import VehicleParams, load_vehicle

ROOT = Path(__file__).resolve().parents[1]
VEHICLE_FILE = ROOT / "models" / "han2025_uuv.yaml"
MOTHERSHIP_FILE = ROOT / "models" / "mothership.yaml"


@pytest.fixture(scope="session")
def vehicle() -> VehicleParams:
    return load_vehicle(VEHICLE_FILE)


@pytest.fixture(scope="session")
def mothership():
    return load_mothership(MOTHERSHIP_FILE)
