"""Vehicle parameters (``models/*.yaml``) as frozen dataclasses (loaded by `model.vehicle`).

Sign conventions are Fossen's (SNAME): added-mass and damping derivatives are
negative numbers, e.g. X_udot = -217 kg means an added mass of +217 kg in surge. The full
matrices (`added_mass_matrix`, `linear_damping_matrix`) are Fossen's M_A and D_L themselves:
positive (semi-)definite, rows and columns in the order surge, sway, heave, roll, pitch, yaw.
Positions are from the body origin (the point the state's position and velocities refer
to), body frame x forward, y starboard, z down [m].

Plausibility bounds (a value outside them is a typo or a unit slip, and would make the
plant stiff or the flight diverge, so it is refused at load time, naming its key):
lengths and sizes `MIN_LENGTH_M`..`MAX_LENGTH_M`; every position (CG, CB, thrusters,
docking hardware) and metacentric height within the vehicle's size, max(length,
diameter), of the origin in each axis (a thruster beyond half of it, |x| > length / 2 or
more than size / 2 off the x axis, outside any hull of those dimensions about the origin,
is a note: flyable, but likely a typo); a full M_A symmetric to `SYMMETRY_TOLERANCE`
(symmetrised with a note); each entry of M_A and D_L at most
`ADDED_MASS_RATIO` and `LINEAR_DAMPING_RATE` x the rigid-body term sqrt(S_i S_j), S the
mass (surge, sway, heave) or moment of inertia about the CG (roll, pitch, yaw); each
quadratic derivative dissipative (<= 0) and at most `QUADRATIC_DAMPING_RATIO` x S_i; each
thrust limit at most `THRUST_TO_WEIGHT` x the weight; the lag's DC gain within
`LAG_DC_GAIN` and a first-order lag's pole within `LAG_POLE_RAD_S`; buoyancy
0..`BUOYANCY_TO_WEIGHT` x the weight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from uuv_casadi.config import require, require_range
from uuv_casadi.model.layout import DOF_NAMES

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]
Matrix6 = tuple[Vec6, Vec6, Vec6, Vec6, Vec6, Vec6]

#: Shortest and longest length or size a vehicle or mother-ship file may state [m].
MIN_LENGTH_M = 1e-3
MAX_LENGTH_M = 1e3
#: |M_A[i, j]| <= ADDED_MASS_RATIO sqrt(S_i S_j) (S: mass or moment of inertia). Added mass
#: is of the order of the displaced water's mass (a neutral hull: ~ its own); a thin plate
#: moving normal to itself reaches ~ its span over its thickness; 1e3 is beyond both.
ADDED_MASS_RATIO = 1e3
#: |D_L[i, j]| <= LINEAR_DAMPING_RATE sqrt(S_i S_j) [1/s]: a time constant of damping alone
#: of at least 1 ms (shipped vehicles: <= 4 1/s; a plant step is >= 0.1 ms).
LINEAR_DAMPING_RATE = 1e3
#: |quadratic_i| <= QUADRATIC_DAMPING_RATIO S_i [1/m in surge, sway, heave; per rad^2 in
#: roll, pitch, yaw] (shipped vehicles: <= 16).
QUADRATIC_DAMPING_RATIO = 1e3
#: A thrust limit of at most this many times the vehicle's weight (1000 g).
THRUST_TO_WEIGHT = 1e3
#: The rpm lag's DC gain (gain / a0): commanded rpm in, about that rpm out (paper: 0.98).
LAG_DC_GAIN = (0.5, 2.0)
#: A first-order lag's pole 1 / time_constant_s within this range [1/s] (the second-order
#: form's a1 and a0 within 1e-6..1e4 bound its poles alike): 0.1 ms to 1000 s.
LAG_POLE_RAD_S = (1e-3, 1e4)
#: A full M_A is symmetric to within this share of its largest |entry|: a published matrix
#: rounded entry by entry (uuv_simulator's RexROV2: 10.774 against 10.775, 3e-7 of its
#: largest) is taken as (M_A + M_A') / 2 with a note; a larger asymmetry is a typo.
SYMMETRY_TOLERANCE = 1e-4
#: Buoyancy B = W + net_buoyancy_N between 0 and this many times the weight W.
BUOYANCY_TO_WEIGHT = 10.0
#: Density of the water the vehicle floats in [kg/m^3]: fresh 1000, sea ~1025, brine ~1240.
WATER_DENSITY_KG_M3 = (900.0, 1300.0)


def require_within(position: tuple[float, ...], field: str, bound_m: float, what: str) -> None:
    """Raise `FieldError` for `field` unless every component of `position` lies within
    +-`bound_m` [m] (`what` names the bound, e.g. "the vehicle's size")."""
    worst = max((abs(c) for c in position), default=0.0)
    require(
        worst <= bound_m,
        field,
        f"expected each coordinate within {what} ({bound_m:g} m) of the origin, "
        f"got {[float(c) for c in position]}",
    )


def require_length(value: float, field: str) -> None:
    """A length or size in [`MIN_LENGTH_M`, `MAX_LENGTH_M`] (`FieldError` otherwise)."""
    require(value > 0, field, f"expected a positive length, got {value:g}")
    require_range(value, field, MIN_LENGTH_M, MAX_LENGTH_M, " m")


@dataclass(frozen=True)
class RigidBody:
    """Mass [kg], inertia about the CG [kg m^2] (moments I_x, I_y, I_z and products
    I_xy, I_xz, I_yz, Fossen eq. 3.33) and the CG's position r_g from the origin [m]."""

    mass_kg: float
    inertia_kg_m2: Vec3
    length_m: float
    diameter_m: float
    inertia_products_kg_m2: Vec3 = (0.0, 0.0, 0.0)
    cg_m: Vec3 = (0.0, 0.0, 0.0)

    def inertia_matrix(self) -> np.ndarray:
        """I_g, 3x3 [kg m^2] (Fossen eq. 3.33: products enter with a minus sign)."""
        ix, iy, iz = self.inertia_kg_m2
        ixy, ixz, iyz = self.inertia_products_kg_m2
        return np.array([[ix, -ixy, -ixz], [-ixy, iy, -iyz], [-ixz, -iyz, iz]])

    def __post_init__(self) -> None:
        require(self.mass_kg > 0, "mass_kg", f"expected a positive mass, got {self.mass_kg}")
        require_range(self.mass_kg, "mass_kg", 1e-3, 1e7, " kg")
        require(
            all(i > 0 for i in self.inertia_kg_m2),
            "inertia_kg_m2",
            f"expected three positive moments of inertia, got {list(self.inertia_kg_m2)}",
        )
        require_length(self.length_m, "length_m")
        require_length(self.diameter_m, "diameter_m")
        eig = np.linalg.eigvalsh(self.inertia_matrix())
        require(
            eig.min() > 0,
            "inertia_products_kg_m2",
            f"expected a positive-definite inertia tensor (smallest eigenvalue {eig.min():g})",
        )
        slack = 1e-9 * float(eig.max())
        require(
            2 * eig.max() <= eig.sum() + slack,
            "inertia_kg_m2",
            "expected a rigid body's inertia: each principal moment at most the sum of the "
            f"other two, got principal moments {[float(f'{e:.6g}') for e in eig]}",
        )
        require_within(self.cg_m, "cg_m", self.size_m, "the vehicle's size")

    @property
    def size_m(self) -> float:
        """The vehicle's largest stated dimension, max(length, diameter) [m]: the bound on
        every position in its file (module docstring)."""
        return max(self.length_m, self.diameter_m)

    @property
    def scale(self) -> np.ndarray:
        """S per DOF: the mass [kg] (surge, sway, heave), the moments of inertia about the
        CG [kg m^2] (roll, pitch, yaw); the yardstick of the hydrodynamic bounds."""
        return np.array([self.mass_kg] * 3 + [float(i) for i in self.inertia_kg_m2])


@dataclass(frozen=True)
class Hydrostatics:
    """Weight and buoyancy, B = W + net_buoyancy_N [N], and where buoyancy acts: either
    the CB's position `cb_m` [m] (Fossen eq. 4.6 with the rigid body's r_g), or the
    shorthand of a CB straight above the CG by the metacentric heights GM_L (pitch) and
    GM_T (roll) [m], which the paper gives."""

    net_buoyancy_N: float
    gm_longitudinal_m: float | None = None
    gm_transverse_m: float | None = None
    cb_m: Vec3 | None = None
    gravity_m_s2: float = 9.81
    water_density_kg_m3: float = 1025.0

    def __post_init__(self) -> None:
        require(self.gravity_m_s2 > 0, "gravity_m_s2", "expected a positive number")
        require_range(self.gravity_m_s2, "gravity_m_s2", 0.1, 100.0, " m/s^2")
        require_range(self.net_buoyancy_N, "net_buoyancy_N", -1e7, 1e7, " N")
        require(self.water_density_kg_m3 > 0, "water_density_kg_m3", "expected a positive number")
        require_range(
            self.water_density_kg_m3, "water_density_kg_m3", *WATER_DENSITY_KG_M3, " kg/m^3"
        )
        shorthand = (self.gm_longitudinal_m, self.gm_transverse_m)
        if self.cb_m is None:
            for name, gm in zip(("gm_longitudinal_m", "gm_transverse_m"), shorthand, strict=True):
                require(gm is not None, name, "expected a metacentric height (or cb_m)")
                require(gm >= 0, name, "expected >= 0 (stable hull)")
        else:
            require(
                shorthand == (None, None),
                "cb_m",
                "expected either cb_m or gm_longitudinal_m/gm_transverse_m, not both",
            )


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

    def matrix(self) -> np.ndarray:
        """M_A = -diag(derivatives) [kg, kg m^2]."""
        return np.diag(-self.vector())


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

    def matrix(self) -> np.ndarray:
        """D_L = -diag(derivatives) [N s/m, N m s/rad]."""
        return np.diag(-self.vector())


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
    """One thruster: position from the origin and unit thrust direction (body frame), and
    optionally its own limits [N] (forward along `direction`, reverse against it, both
    positive), rated rpm and rpm lag; unset ones come from the `Thrusters` block."""

    name: str
    position_m: Vec3
    direction: Vec3
    forward_max_N: float | None = None
    reverse_max_N: float | None = None
    rated_rpm: float | None = None
    lag: RpmLag | None = None

    def __post_init__(self) -> None:
        norm = float(np.linalg.norm(self.direction))
        require(abs(norm - 1.0) < 1e-6, "direction", f"expected a unit vector, norm is {norm:g}")
        for name in ("forward_max_N", "reverse_max_N"):
            value = getattr(self, name)
            if value is not None:
                require_range(value, name, 1e-3, 1e6, " N")
        if self.rated_rpm is not None:
            require_range(self.rated_rpm, "rated_rpm", 1.0, 1e5, " rpm")


@dataclass(frozen=True)
class RpmLag:
    """Commanded-to-actual rpm transfer function G(s), of either order:

    - second order, G(s) = gain / (s^2 + a1 s + a0) (the paper's eq. 7): `gain`, `a1` [1/s]
      and `a0` [1/s^2];
    - first order, G(s) = gain / (time_constant_s s + 1), as published sets state a
      thruster (one time constant [s]): `time_constant_s`, and `gain` (the DC gain,
      default 1).

    A first-order lag's pole lies within `LAG_POLE_RAD_S`, a pair's a1 and a0 within
    1e-6..1e4; either's DC gain within `LAG_DC_GAIN`.
    """

    gain: float | None = None
    a1: float | None = None
    a0: float | None = None
    time_constant_s: float | None = None

    def __post_init__(self) -> None:
        if self.time_constant_s is not None:
            self._check_first_order()
        else:
            self._check_second_order()
        lo, hi = LAG_DC_GAIN
        form = "gain" if self.order == 1 else "gain / a0"
        require(
            lo <= self.dc_gain <= hi,
            "gain",
            f"expected a DC gain {form} in [{lo:g}, {hi:g}] (rpm out per rpm commanded), "
            f"got {self.dc_gain:g}",
        )

    def _check_first_order(self) -> None:
        given = [k for k in ("a1", "a0") if getattr(self, k) is not None]
        require(
            not given,
            given[0] if given else "a1",
            "expected either time_constant_s (a first-order lag) or gain, a1 and a0 (a "
            "second-order one), not both",
        )
        tau = self.time_constant_s
        require(
            math.isfinite(tau) and tau > 0,
            "time_constant_s",
            f"expected a positive time constant (a stable lag), got {tau}",
        )
        lo, hi = LAG_POLE_RAD_S
        require_range(tau, "time_constant_s", 1.0 / hi, 1.0 / lo, " s")
        if self.gain is None:
            object.__setattr__(self, "gain", 1.0)
        require(math.isfinite(self.gain) and self.gain > 0, "gain", "expected a positive gain")

    def _check_second_order(self) -> None:
        missing = [k for k in ("gain", "a1", "a0") if getattr(self, k) is None]
        require(
            not missing,
            missing[0] if missing else "gain",
            "missing: a lag is either time_constant_s [s] (first order) or gain, a1 and a0 "
            "of gain / (s^2 + a1 s + a0) (second order)",
        )
        require(self.a1 > 0, "a1", f"expected a1 > 0 (a stable lag), got {self.a1}")
        require(self.a0 > 0, "a0", f"expected a0 > 0 (a stable lag), got {self.a0}")
        require(self.gain > 0, "gain", "expected a positive gain")
        for name in ("gain", "a1", "a0"):
            require_range(getattr(self, name), name, 1e-6, 1e4)

    @property
    def order(self) -> int:
        """1 (`time_constant_s` given) or 2."""
        return 1 if self.time_constant_s is not None else 2

    @property
    def poles(self) -> np.ndarray:
        """The roots of G's denominator [1/s] (complex for an underdamped pair)."""
        if self.order == 1:
            return np.array([-1.0 / self.time_constant_s])
        return np.roots([1.0, self.a1, self.a0])

    @property
    def natural_frequency_rad_s(self) -> float:
        """omega_n = sqrt(a0) [rad/s]; for a first-order lag its corner frequency 1 / tau."""
        if self.order == 1:
            return 1.0 / self.time_constant_s
        return float(np.sqrt(self.a0))

    @property
    def damping_ratio(self) -> float | None:
        """zeta = a1 / (2 sqrt(a0)); None for a first-order lag (it has no pair)."""
        if self.order == 1:
            return None
        return self.a1 / (2.0 * np.sqrt(self.a0))

    @property
    def dc_gain(self) -> float:
        """G(0): rpm out per rpm commanded in the steady state."""
        if self.order == 1:
            return self.gain
        return self.gain / self.a0


@dataclass(frozen=True)
class Thrusters:
    """The thruster set: the shared shorthand (one limit for both signs [N], rated rpm,
    rpm lag) and the units, each of which may override it.

    The thrust map of unit i is T = K_f n^2 for n >= 0 and -K_r n^2 below, with
    K_f = forward_max / rated_rpm^2 and K_r = reverse_max / rated_rpm^2: the rated rpm
    gives the rated thrust in either direction. The lag is `lag` unless the unit has its
    own; the controller's model of the lag is the shared `lag`.
    """

    rated_rpm: float
    lag: RpmLag
    units: tuple[Thruster, ...]
    max_thrust_N: float | None = None

    def __post_init__(self) -> None:
        if self.max_thrust_N is not None:
            require(self.max_thrust_N > 0, "max_thrust_N", "expected a positive thrust limit")
            require_range(self.max_thrust_N, "max_thrust_N", 1e-3, 1e6, " N")
        require(self.rated_rpm > 0, "rated_rpm", "expected a positive rpm")
        require_range(self.rated_rpm, "rated_rpm", 1.0, 1e5, " rpm")
        require(len(self.units) > 0, "units", "expected at least one thruster")
        names = [u.name for u in self.units]
        require(len(set(names)) == len(names), "units", f"expected distinct names, got {names}")
        for unit in self.units:
            unset = [k for k in ("forward_max_N", "reverse_max_N") if getattr(unit, k) is None]
            require(
                self.max_thrust_N is not None or not unset,
                "max_thrust_N",
                f"expected a shared limit: thruster {unit.name} has no {', '.join(unset)}",
            )

    def _per_unit(self, key: str, shared: float | None) -> np.ndarray:
        """Each unit's `key`, or the `shared` value where it has none."""
        values = [getattr(u, key) for u in self.units]
        return np.array([shared if v is None else v for v in values], dtype=float)

    @property
    def upper_N(self) -> np.ndarray:
        """Largest thrust of each unit along its direction [N]."""
        return self._per_unit("forward_max_N", self.max_thrust_N)

    @property
    def lower_N(self) -> np.ndarray:
        """Smallest (most negative) thrust of each unit [N]."""
        return -self._per_unit("reverse_max_N", self.max_thrust_N)

    @property
    def rated_rpms(self) -> np.ndarray:
        return self._per_unit("rated_rpm", self.rated_rpm)

    @property
    def forward_coefficients(self) -> np.ndarray:
        """K_f per unit [N/rpm^2]."""
        return self.upper_N / self.rated_rpms**2

    @property
    def reverse_coefficients(self) -> np.ndarray:
        """K_r per unit [N/rpm^2]."""
        return -self.lower_N / self.rated_rpms**2

    @property
    def lags(self) -> tuple[RpmLag, ...]:
        return tuple(self.lag if u.lag is None else u.lag for u in self.units)

    @property
    def symmetric(self) -> bool:
        """Whether every unit has one limit for both signs."""
        return bool(np.array_equal(self.upper_N, -self.lower_N))


@dataclass(frozen=True)
class DockingHardware:
    """The UUV's belly docking rod tip and downward camera, body frame [m]."""

    rod_tip_m: Vec3
    camera_m: Vec3


@dataclass(frozen=True)
class VehicleParams:
    """All parameters of one vehicle; see ``models/han2025_uuv.yaml``.

    Added mass and linear damping come either as the diagonal derivatives (`added_mass`,
    `linear_damping`) or as full 6x6 matrices (`added_mass_matrix` = M_A, symmetric
    positive semi-definite; `linear_damping_matrix` = D_L, x' D_L x >= 0).
    `controlled_dofs` names the DOFs the controller commands (`model.layout.DOF_NAMES`;
    default: every DOF the thrusters act on, if they can command them independently);
    `predicted_dofs` names passive DOFs the prediction model keeps as states.
    """

    name: str
    rigid_body: RigidBody
    hydrostatics: Hydrostatics
    quadratic_damping: QuadraticDamping
    thrusters: Thrusters
    docking: DockingHardware
    added_mass: AddedMass | None = None
    added_mass_matrix: Matrix6 | None = None
    linear_damping: LinearDamping | None = None
    linear_damping_matrix: Matrix6 | None = None
    controlled_dofs: tuple[str, ...] | None = None
    predicted_dofs: tuple[str, ...] = ()
    #: What loading changed or found doubtful but flyable (a symmetrised M_A, a thruster
    #: outside the stated hull), one line each; the scenario loader reports them as warnings.
    notes: tuple[str, ...] = field(default=(), init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "notes", ())
        for short, full in (
            ("added_mass", "added_mass_matrix"),
            ("linear_damping", "linear_damping_matrix"),
        ):
            given = [k for k in (short, full) if getattr(self, k) is not None]
            require(len(given) == 1, short, f"expected exactly one of {short} or {full}")
        self._check_dof_names()
        self._check_positions()
        self._check_coefficients()
        self._symmetrise_added_mass()
        d_l = self.linear_damping_matrix_array
        eig = np.linalg.eigvalsh(0.5 * (d_l + d_l.T)).min()
        require(
            eig >= -1e-9 * max(1.0, float(np.abs(d_l).max())),
            "linear_damping" if self.linear_damping is not None else "linear_damping_matrix",
            f"expected damping that dissipates (x' D_L x >= 0; smallest eigenvalue {eig:g})",
        )

    def _note(self, text: str) -> None:
        object.__setattr__(self, "notes", (*self.notes, text))

    def _symmetrise_added_mass(self) -> None:
        """A full M_A symmetric to `SYMMETRY_TOLERANCE` x its largest |entry|, replaced by
        (M_A + M_A') / 2 with a note saying by how much; beyond it a `FieldError` naming the
        entry (i, j) that differs most and both values."""
        if self.added_mass_matrix is None:
            return
        m_a = np.array(self.added_mass_matrix, dtype=float)
        gap = np.abs(m_a - m_a.T)
        i, j = (int(k) for k in np.unravel_index(int(np.argmax(gap)), gap.shape))
        i, j = min(i, j), max(i, j)
        worst, scale = float(gap[i, j]), float(np.abs(m_a).max())
        if worst == 0.0:
            return
        pair = f"M_A[{i}][{j}] = {m_a[i, j]:g}, M_A[{j}][{i}] = {m_a[j, i]:g}"
        require(
            worst <= SYMMETRY_TOLERANCE * scale,
            f"added_mass_matrix[{i}][{j}]",
            f"expected a symmetric M_A: {pair} differ by {worst:.4g}, more than "
            f"{SYMMETRY_TOLERANCE:g} x its largest |entry| {scale:g}",
        )
        sym = 0.5 * (m_a + m_a.T)
        object.__setattr__(self, "added_mass_matrix", tuple(tuple(map(float, r)) for r in sym))
        self._note(
            f"added_mass_matrix: symmetrised as (M_A + M_A')/2; the largest asymmetry, {pair}, "
            f"is {worst:.4g} ({worst / scale:.2g} of its largest |entry| {scale:g})"
        )

    def _check_dof_names(self) -> None:
        """`controlled_dofs` and `predicted_dofs`: known, distinct DOF names, each error
        under its own key."""
        for key in ("controlled_dofs", "predicted_dofs"):
            names = getattr(self, key)
            if names is None:
                continue
            for i, name in enumerate(names):
                require(
                    name in DOF_NAMES,
                    f"{key}[{i}]",
                    f"unknown DOF {name!r} (expected one of {', '.join(DOF_NAMES)})",
                )
                require(name not in names[:i], f"{key}[{i}]", f"{name} is listed twice")
        require(
            self.controlled_dofs is None or len(self.controlled_dofs) > 0,
            "controlled_dofs",
            "expected at least one DOF (or leave it out: the DOFs the thrusters act on)",
        )

    def _check_positions(self) -> None:
        """Every position and metacentric height within the vehicle's size of the origin."""
        size = self.rigid_body.size_m
        what = "the vehicle's size"
        hs = self.hydrostatics
        if hs.cb_m is not None:
            require_within(hs.cb_m, "hydrostatics.cb_m", size, what)
        for key in ("gm_longitudinal_m", "gm_transverse_m"):
            value = getattr(hs, key)
            require(
                value is None or value <= size,
                f"hydrostatics.{key}",
                f"expected a metacentric height within {what} ({size:g} m), got {value}",
            )
        half_length, half_size = self.rigid_body.length_m / 2, size / 2
        for i, unit in enumerate(self.thrusters.units):
            require_within(unit.position_m, f"thrusters.units[{i}].position_m", size, what)
            x, y, z = unit.position_m
            radius = float(np.hypot(y, z))
            if abs(x) > half_length * (1 + 1e-9) or radius > half_size * (1 + 1e-9):
                self._note(
                    f"thrusters.units[{i}].position_m: thruster {unit.name} at x = {x:g} m, "
                    f"{radius:.4g} m off the x axis, lies outside a hull of the stated "
                    f"length_m {self.rigid_body.length_m:g} m (|x| <= {half_length:g} m) and "
                    f"size {size:g} m (off-axis <= {half_size:g} m) about the origin; check "
                    "the position or the dimensions"
                )
        for key in ("rod_tip_m", "camera_m"):
            require_within(getattr(self.docking, key), f"docking.{key}", size, what)

    def _check_coefficients(self) -> None:
        """Added mass, damping, thrust limits and buoyancy against the rigid body's mass,
        inertia and weight (module docstring)."""
        scale = self.rigid_body.scale
        pair = np.sqrt(np.outer(scale, scale))
        for name, array, bound, unit in (
            ("added_mass", self.added_mass_matrix_array, ADDED_MASS_RATIO, ""),
            ("linear_damping", self.linear_damping_matrix_array, LINEAR_DAMPING_RATE, " 1/s"),
        ):
            ratio = np.abs(array) / pair
            i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            require(
                ratio[i, j] <= bound,
                _matrix_key(self, name, int(i), int(j)),
                f"expected |entry| <= {bound:g}{unit} x the rigid-body mass or inertia "
                f"{pair[i, j]:.4g} = {bound * pair[i, j]:.4g}, got {array[i, j]:g}",
            )
        quad = self.quadratic_damping.vector()
        names = [f.name for f in fields(QuadraticDamping)]
        for k, (name, value) in enumerate(zip(names, quad, strict=True)):
            key = f"quadratic_damping.{name}"
            require(value <= 0, key, f"expected <= 0 (Fossen's sign: dissipative), got {value:g}")
            bound = QUADRATIC_DAMPING_RATIO * scale[k]
            require(
                abs(value) <= bound,
                key,
                f"expected |{name}| <= {QUADRATIC_DAMPING_RATIO:g} x the rigid-body mass or "
                f"inertia {scale[k]:.4g} = {bound:.4g}, got {value:g}",
            )
        weight = self.weight_N
        thr = self.thrusters
        limit = THRUST_TO_WEIGHT * weight
        if thr.max_thrust_N is not None:
            require(
                thr.max_thrust_N <= limit,
                "thrusters.max_thrust_N",
                f"expected at most {THRUST_TO_WEIGHT:g} x the weight ({limit:.4g} N), "
                f"got {thr.max_thrust_N:g}",
            )
        for i, unit in enumerate(thr.units):
            for key in ("forward_max_N", "reverse_max_N"):
                value = getattr(unit, key)
                require(
                    value is None or value <= limit,
                    f"thrusters.units[{i}].{key}",
                    f"expected at most {THRUST_TO_WEIGHT:g} x the weight ({limit:.4g} N), "
                    f"got {value}",
                )
        top = BUOYANCY_TO_WEIGHT * weight
        require(
            0 <= self.buoyancy_N <= top,
            "hydrostatics.net_buoyancy_N",
            f"expected a buoyancy W + net_buoyancy_N between 0 and {BUOYANCY_TO_WEIGHT:g} W "
            f"(W = {weight:.4g} N), got {self.buoyancy_N:.4g} N",
        )

    @property
    def added_mass_matrix_array(self) -> np.ndarray:
        """M_A, 6x6 [kg, kg m, kg m^2]."""
        if self.added_mass_matrix is not None:
            return np.array(self.added_mass_matrix, dtype=float)
        return self.added_mass.matrix()

    @property
    def linear_damping_matrix_array(self) -> np.ndarray:
        """D_L, 6x6 [N s/m, N s, N m s/rad]."""
        if self.linear_damping_matrix is not None:
            return np.array(self.linear_damping_matrix, dtype=float)
        return self.linear_damping.matrix()

    @property
    def weight_N(self) -> float:
        return self.rigid_body.mass_kg * self.hydrostatics.gravity_m_s2

    def restoring_arms(self) -> tuple[float, float, float, float]:
        """(a_x, a_y, h_T, h_L) [N m] of the restoring moments (Fossen eq. 4.6):
        a = W r_g - B r_b, h_T = h_L = a_z; with the metacentric shorthand the CB sits
        above the CG by GM_T (roll) or GM_L (pitch), so a_z = z_g (W - B) + B GM."""
        w, b = self.weight_N, self.buoyancy_N
        hs, r_g = self.hydrostatics, self.rigid_body.cg_m
        if hs.cb_m is not None:
            a = [g * w - c * b for g, c in zip(r_g, hs.cb_m, strict=True)]
            return a[0], a[1], a[2], a[2]
        wb = w - b
        return (
            r_g[0] * wb,
            r_g[1] * wb,
            r_g[2] * wb + b * hs.gm_transverse_m,
            r_g[2] * wb + b * hs.gm_longitudinal_m,
        )

    @property
    def buoyancy_N(self) -> float:
        return self.weight_N + self.hydrostatics.net_buoyancy_N


def _matrix_key(params: VehicleParams, short: str, i: int, j: int) -> str:
    """The key of entry (i, j) of M_A or D_L as the file states it: `short.<derivative>`
    for the diagonal form (i = j), `short_matrix[i][j]` for the full one."""
    diagonal = getattr(params, short)
    if diagonal is not None:
        return f"{short}.{fields(diagonal)[i].name}"
    return f"{short}_matrix[{i}][{j}]"
