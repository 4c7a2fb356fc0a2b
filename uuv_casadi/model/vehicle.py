"""Load a vehicle parameter file and check what only the assembled model can tell: a
positive-definite mass matrix and a thruster layout that reaches every controlled DOF."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uuv_casadi.config import from_mapping, load_yaml
from uuv_casadi.errors import ConfigError
from uuv_casadi.model.dynamics import mass_matrix
from uuv_casadi.model.layout import CONTROLLED_DOFS
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import allocation_matrix


def load_vehicle(path: str | Path) -> VehicleParams:
    """Load and validate a vehicle parameter file (`ConfigError` naming file and key)."""
    source = str(path)
    params = from_mapping(VehicleParams, load_yaml(path), source)
    eig = np.linalg.eigvalsh(mass_matrix(params))
    if eig.min() <= 0:
        raise ConfigError(
            source,
            "added_mass",
            f"the mass matrix M_RB + M_A is not positive definite (min eigenvalue {eig.min():g})",
        )
    rank = np.linalg.matrix_rank(allocation_matrix(params.thrusters)[list(CONTROLLED_DOFS), :])
    if rank != len(CONTROLLED_DOFS):
        raise ConfigError(
            source,
            "thrusters.units",
            f"the layout cannot produce all {len(CONTROLLED_DOFS)} controlled forces/moments "
            f"(rank {rank} < {len(CONTROLLED_DOFS)})",
        )
    return params
