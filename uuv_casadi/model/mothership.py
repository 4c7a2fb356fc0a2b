"""Mother-ship geometry (``models/mothership.yaml``): fork, light array, USBL transponder.

Plausibility bounds as for a vehicle (`model.params`): length and diameter within
`MIN_LENGTH_M`..`MAX_LENGTH_M`, every position on it and the fork's mouth height within
its size, max(length, diameter), of its CG in each axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from uuv_casadi.config import from_mapping, load_yaml, require
from uuv_casadi.model.params import Vec3, require_length, require_within


@dataclass(frozen=True)
class Fork:
    """The Y-shaped docking fork: root position [m], mouth height [m], opening angle [deg]."""

    position_m: Vec3
    entry_height_m: float
    opening_angle_deg: float

    def __post_init__(self) -> None:
        require(self.entry_height_m >= 0, "entry_height_m", "expected a height >= 0")
        require(
            0 < self.opening_angle_deg < 180,
            "opening_angle_deg",
            f"expected an angle in (0, 180), got {self.opening_angle_deg}",
        )


@dataclass(frozen=True)
class MothershipParams:
    """The mother ship's size and the docking hardware on its deck (body frame, from its CG)."""

    name: str
    length_m: float
    diameter_m: float
    fork: Fork
    light_array_m: Vec3
    usbl_transponder_m: Vec3

    def __post_init__(self) -> None:
        require_length(self.length_m, "length_m")
        require_length(self.diameter_m, "diameter_m")
        size = max(self.length_m, self.diameter_m)
        what = "the mother ship's size"
        for key in ("fork.position_m", "light_array_m", "usbl_transponder_m"):
            owner, _, name = key.rpartition(".")
            position = getattr(self.fork if owner else self, name)
            require_within(position, key, size, what)
        require(
            self.fork.entry_height_m <= size,
            "fork.entry_height_m",
            f"expected a height within {what} ({size:g} m), got {self.fork.entry_height_m:g}",
        )


def load_mothership(path: str | Path) -> MothershipParams:
    """Load and validate a mother-ship parameter file."""
    return from_mapping(MothershipParams, load_yaml(path), str(path))
