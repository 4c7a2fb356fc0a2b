"""Vehicle parameters (``models/*.yaml``) as frozen dataclasses (loaded by `model.vehicle`).

Sign conventions are Fossen's (SNAME): added-mass and damping derivatives are
negative numbers, e.g. X_udot = -217 kg means an added mass of +217 kg in surge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uuv_casadi.config import require, require_range

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class RigidBody:
    """Mass [kg] and principal moments of inertia about the CG [kg m^2]; CG at the origin."""

    mass_kg: float
    inertia_kg_m2: Vec3
    length_m: float
    diameter_m: float

    def __post_init__(self) -> None:
        require(self.mass_kg > 0, "mass_kg", f"expected a positive mass, got {self.mass_kg}")
        require_range(self.mass_kg, "mass_kg", 1e-3, 1e7, " kg")
        require(
            all(i > 0 for i in self.inertia_kg_m2),
            "inertia_kg_m2",
            f"expected three positive moments of inertia, got {list(self.inertia_kg_m2)}",
        )
        require(self.length_m > 0, "length_m", "expected a positive length")
        require(self.diameter_m > 0, "diameter_m", "expected a positive diameter")


@dataclass(frozen=True)
class Hydrostatics:
    """Weight/buoyancy: B = W + net_buoyancy_N; CB above CG by the metacentric heights [m]."""

    net_buoyancy_N: float
    gm_longitudinal_m: float
    gm_transverse_m: float
    gravity_m_s2: float = 9.81
    water_density_kg_m3: float = 1025.0

    def __post_init__(self) -> None:
        require(self.gravity_m_s2 > 0, "gravity_m_s2", "expected a positive number")
        require_range(self.gravity_m_s2, "gravity_m_s2", 0.1, 100.0, " m/s^2")
        require_range(self.net_buoyancy_N, "net_buoyancy_N", -1e7, 1e7, " N")
        require(self.water_density_kg_m3 > 0, "water_density_kg_m3", "expected a positive number")
        require(self.gm_longitudinal_m >= 0, "gm_longitudinal_m", "expected >= 0 (stable hull)")
        require(self.gm_transverse_m >= 0, "gm_transverse_m", "expected >= 0 (stable hull)")


@dataclass(frozen=True)
class AddedMass:
    """Added-mass derivatives [kg, kg m^2], Fossen's sign (negative)."""

    X_udot: float
    Y_vdot: float
    Z_wdot: float
    K_pdot: float
    M_qdot: float
    N_rdot: float

    def vector(self) -> np.ndarray:
        return np.array(
            [self.X_udot, self.Y_vdot, self.Z_wdot, self.K_pdot, self.M_qdot, self.N_rdot]
        )


@dataclass(frozen=True)
class LinearDamping:
    """Linear damping derivatives [N s/m, N m s/rad], negative."""

    X_u: float
    Y_v: float
    Z_w: float
    K_p: float
    M_q: float
    N_r: float

    def vector(self) -> np.ndarray:
        return np.array([self.X_u, self.Y_v, self.Z_w, self.K_p, self.M_q, self.N_r])


@dataclass(frozen=True)
class QuadraticDamping:
    """Quadratic damping derivatives [kg/m, kg m^2/rad^2], negative."""

    X_uu: float
    Y_vv: float
    Z_ww: float
    K_pp: float
    M_qq: float
    N_rr: float

    def vector(self) -> np.ndarray:
        return np.array([self.X_uu, self.Y_vv, self.Z_ww, self.K_pp, self.M_qq, self.N_rr])


@dataclass(frozen=True)
class Thruster:
    """One thruster: position from the CG and unit thrust direction, body frame."""

    name: str
    position_m: Vec3
    direction: Vec3

    def __post_init__(self) -> None:
        norm = float(np.linalg.norm(self.direction))
        require(abs(norm - 1.0) < 1e-6, "direction", f"expected a unit vector, norm is {norm:g}")


@dataclass(frozen=True)
class RpmLag:
    """Commanded-to-actual rpm transfer function G(s) = gain / (s^2 + a1 s + a0)."""

    gain: float
    a1: float
    a0: float

    def __post_init__(self) -> None:
        require(self.a1 > 0, "a1", f"expected a1 > 0 (a stable lag), got {self.a1}")
        require(self.a0 > 0, "a0", f"expected a0 > 0 (a stable lag), got {self.a0}")
        require(self.gain > 0, "gain", "expected a positive gain")
        for name in ("gain", "a1", "a0"):
            require_range(getattr(self, name), name, 1e-6, 1e4)

    @property
    def natural_frequency_rad_s(self) -> float:
        return float(np.sqrt(self.a0))

    @property
    def damping_ratio(self) -> float:
        return self.a1 / (2.0 * np.sqrt(self.a0))

    @property
    def dc_gain(self) -> float:
        return self.gain / self.a0


@dataclass(frozen=True)
class Thrusters:
    """The thruster set: geometry, per-thruster limit [N], rated rpm and rpm lag."""

    max_thrust_N: float
    rated_rpm: float
    lag: RpmLag
    units: tuple[Thruster, ...]

    def __post_init__(self) -> None:
        require(self.max_thrust_N > 0, "max_thrust_N", "expected a positive thrust limit")
        require_range(self.max_thrust_N, "max_thrust_N", 1e-3, 1e6, " N")
        require(self.rated_rpm > 0, "rated_rpm", "expected a positive rpm")
        require_range(self.rated_rpm, "rated_rpm", 1.0, 1e5, " rpm")
        require(len(self.units) > 0, "units", "expected at least one thruster")

    @property
    def thrust_coefficient(self) -> float:
        """K in T = K n|n| [N/rpm^2], chosen so the rated rpm gives max_thrust_N."""
        return self.max_thrust_N / self.rated_rpm**2


@dataclass(frozen=True)
class DockingHardware:
    """The UUV's belly docking rod tip and downward camera, body frame [m]."""

    rod_tip_m: Vec3
    camera_m: Vec3


@dataclass(frozen=True)
class VehicleParams:
    """All parameters of one vehicle; see ``models/han2025_uuv.yaml``."""

    name: str
    rigid_body: RigidBody
    hydrostatics: Hydrostatics
    added_mass: AddedMass
    linear_damping: LinearDamping
    quadratic_damping: QuadraticDamping
    thrusters: Thrusters
    docking: DockingHardware

    @property
    def weight_N(self) -> float:
        return self.rigid_body.mass_kg * self.hydrostatics.gravity_m_s2

    @property
    def buoyancy_N(self) -> float:
        return self.weight_N + self.hydrostatics.net_buoyancy_N
