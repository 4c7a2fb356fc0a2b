"""Can a passive roll or pitch be left to the hydrostatics? A load-time check.

For each passive rotation (roll, pitch: a DOF the controller does not command) it puts
the largest steady moment that can act on it at a speed through the water U against the
largest restoring moment, h = a_z (`VehicleParams.restoring_arms`, B GM for a CB above
the CG; h <= 0, a CG at or above the CB, has no upright equilibrium even at rest) at 90
degrees of heel:

  allocation:   sum_j |(B_p P)_j| F_j(U), the passive moment of the thrusts that hold U
                against the drag in surge, sway and heave, F_j = |D_j| U + |D_jj| U^2
                (plus the net buoyancy in heave, which the thrusters always carry);
  hydrodynamic: max over directions |nu_1| = U of |(nu_1 x M_A11 nu_1)_d| (the Munk
                moment, (Z_wdot - Y_vdot) v w in roll for a diagonal M_A: at most
                |Z_wdot - Y_vdot| U^2 / 2) plus the linear damping's coupling
                |D_L[d, :3]|_2 U.

Their sum Q(U) against h gives the static heel asin(Q / h); Q >= h has no equilibrium:
the vehicle would capsize (roll) or pitch over. Q bounds every direction of nu_1 at once,
so one figure holds forward and reversing, sideways and vertical alike. It is checked at
each `MissionSpeed` the mission asks for (`mission.speeds`): no equilibrium at a steady
one is an error; a small margin, or none at what a step of the reference may make the
controller fly (up to the top speed), a warning. Steady figures, so a lower bound on what
a manoeuvre asks: the run itself ends as `capsized` past its attitude limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uuv_casadi.model.layout import DOF_NAMES
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import control_layout, passive_forces

#: A static heel beyond this is reported as a small margin [deg].
HEEL_WARNING_DEG = 10.0
_ROTATIONS = (3, 4)  # roll, pitch: the DOFs with a restoring moment


def munk_coefficient(added: np.ndarray, axis: int) -> float:
    """max over unit nu of |(nu x A nu)_axis| for the 3x3 translational added mass A: the
    quadratic form nu' Q nu with Q = -S(e_axis) A, so the largest |eigenvalue| of its
    symmetric part [N m s^2/m^2]."""
    e = np.zeros(3)
    e[axis] = 1.0
    s_e = np.array([[0.0, -e[2], e[1]], [e[2], 0.0, -e[0]], [-e[1], e[0], 0.0]])
    q = -s_e @ added
    return float(np.abs(np.linalg.eigvalsh(0.5 * (q + q.T))).max())


@dataclass(frozen=True)
class MissionSpeed:
    """A speed through the water [m/s] a mission asks of its vehicle, what asks it (read
    in brackets after "at U m/s through the water"; "" for a bare speed) and whether it is flown
    steadily (False: a step of the reference may have the controller fly it briefly)."""

    speed_m_s: float
    what: str = ""
    steady: bool = True

    def at(self) -> str:
        """ "at U m/s through the water[ (what)]"."""
        what = f" ({self.what})" if self.what else ""
        return f"at {self.speed_m_s:.2f} m/s through the water{what}"


@dataclass(frozen=True)
class PassiveMoment:
    """One passive rotation's steady moments at speed U [N m]: Q(U) = c0 + c1 U + c2 U^2."""

    dof: int
    restoring_Nm: float
    constant_Nm: float  # the net buoyancy's share through the allocation
    per_speed: float  # [N m s/m]
    per_speed_squared: float  # [N m s^2/m^2]

    @property
    def name(self) -> str:
        return DOF_NAMES[self.dof]

    def moment(self, speed_m_s: float) -> float:
        u = speed_m_s
        return self.constant_Nm + self.per_speed * u + self.per_speed_squared * u**2

    @property
    def overturn(self) -> str:
        return "capsize" if self.name == "roll" else "pitch over"

    def heel_deg(self, speed_m_s: float) -> float | None:
        """The static heel at `speed_m_s` [deg], None where there is no equilibrium."""
        ratio = self.moment(speed_m_s) / self.restoring_Nm if self.restoring_Nm > 0 else math.inf
        return math.degrees(math.asin(ratio)) if ratio < 1 else None

    def capsize_speed_m_s(self) -> float:
        """The speed above which Q(U) >= h (inf if never, 0 if already at rest)."""
        if self.moment(0.0) >= self.restoring_Nm:
            return 0.0
        roots = np.roots(
            [self.per_speed_squared, self.per_speed, self.constant_Nm - self.restoring_Nm]
        )
        real = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and r.real > 0]
        return min(real) if real else math.inf

    def holds(self) -> str:
        """Up to which speed an upright equilibrium exists, in words."""
        limit = self.capsize_speed_m_s()
        if limit == 0.0:
            return "no upright equilibrium even at rest"
        if not math.isfinite(limit):
            return "an equilibrium at every speed"
        return f"an equilibrium only below {limit:.2f} m/s, in any direction"

    def describe(self, speed_m_s: float | MissionSpeed) -> str:
        """The moments at a speed [m/s], the static heel there and up to which speed the
        rotation has an equilibrium: one line for `model show` and `check`'s warnings."""
        speed = speed_m_s if isinstance(speed_m_s, MissionSpeed) else MissionSpeed(speed_m_s)
        u = speed.speed_m_s
        heel = self.heel_deg(u)
        state = f"static heel {heel:.1f} deg" if heel is not None else "no equilibrium there"
        return (
            f"{self.name} is passive: {speed.at()}, up to {self.moment(u):.3g} N m act on "
            f"it against a restoring moment of at most {self.restoring_Nm:.3g} N m ({state}; "
            f"{self.holds()})"
        )

    def refusal(self, speed: MissionSpeed) -> str:
        """The error of a speed with no equilibrium: what, how much, and the fix."""
        u = speed.speed_m_s
        where = "at rest" if u == 0 and not speed.what else speed.at()
        if self.restoring_Nm <= 0:
            why = (
                f"its restoring moment a_z = {self.restoring_Nm:.3g} N m is not positive "
                "(the CG must sit below the CB): no upright equilibrium even at rest"
            )
        else:
            why = (
                f"up to {self.moment(u):.3g} N m > restoring {self.restoring_Nm:.3g} N m "
                f"(it has {self.holds()})"
            )
        return f"passive {self.name} would {self.overturn} {where}: {why}; control {self.name}"


def passive_moments(params: VehicleParams) -> tuple[PassiveMoment, ...]:
    """The steady moment model of every passive roll or pitch (module docstring)."""
    layout = control_layout(params)
    coupling = passive_forces(params)
    lin = np.abs(np.diag(params.linear_damping_matrix_array))
    quad = np.abs(params.quadratic_damping.vector())
    added = params.added_mass_matrix_array[:3, :3]
    d_l = params.linear_damping_matrix_array
    _, _, h_t, h_l = params.restoring_arms()
    out = []
    for row, dof in enumerate(layout.passive):
        if dof not in _ROTATIONS:
            continue
        per_force = {d: abs(coupling[row, j]) for j, d in enumerate(layout.controlled) if d < 3}
        constant = per_force.get(2, 0.0) * abs(params.hydrostatics.net_buoyancy_N)
        per_speed = sum(c * lin[d] for d, c in per_force.items())
        per_speed += float(np.linalg.norm(d_l[dof, :3]))
        munk = munk_coefficient(added, dof - 3)
        per_speed2 = sum(c * quad[d] for d, c in per_force.items())
        per_speed2 += munk if munk > 1e-9 * float(np.abs(added).max()) else 0.0
        out.append(
            PassiveMoment(
                dof=dof,
                restoring_Nm=float(h_t if dof == 3 else h_l),
                constant_Nm=float(constant),
                per_speed=float(per_speed),
                per_speed_squared=float(per_speed2),
            )
        )
    return tuple(out)


def authority_findings(
    params: VehicleParams, speeds: float | Sequence[MissionSpeed]
) -> tuple[list[str], list[str]]:
    """(errors, warnings) at the speeds a mission asks for (a bare speed [m/s]: one steady
    `MissionSpeed`): per passive rotation, no equilibrium at a steady speed is an error
    (the fastest such), a static heel beyond `HEEL_WARNING_DEG` at the fastest steady
    speed a warning, and no equilibrium at a step's speed a warning."""
    if not isinstance(speeds, Sequence):
        speeds = (MissionSpeed(float(speeds)),)
    steady = sorted((s for s in speeds if s.steady), key=lambda s: -s.speed_m_s)
    brief = sorted((s for s in speeds if not s.steady), key=lambda s: -s.speed_m_s)
    errors, warnings = [], []
    for passive in passive_moments(params):
        over = [s for s in steady if passive.heel_deg(s.speed_m_s) is None]
        if over:
            errors.append(passive.refusal(over[0]))
            continue
        if steady and (passive.heel_deg(steady[0].speed_m_s) or 0.0) > HEEL_WARNING_DEG:
            warnings.append(passive.describe(steady[0]))
        over = [s for s in brief if passive.heel_deg(s.speed_m_s) is None]
        if over:
            warnings.append(passive.refusal(over[0]).replace(" would ", " may ", 1))
    return errors, warnings
