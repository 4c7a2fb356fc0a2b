"""The paper's PID baseline (Han et al. 2025, §5.1; docs/paper.md §8): one decoupled loop per
commanded DOF (the paper's vehicle: five).

Discrete interpretation (a documented default, not stated by the paper). Called once every
control period dt, each loop computes

    u_k = P e_k + I sum_{j<=k} e_j + D (e_k - e_{k-1}),

with a plain sum (not multiplied by dt) and a first difference (not divided by dt). The
paper's D gains only make physical sense this way: D (e_k - e_{k-1}) ~ (D dt) e_dot, so the
continuous derivative gain is D dt (x: 4000 * 0.1 = 400 N s/m on the 1657 kg surge mass
m - X_udot with P = 80 N/m gives a damping ratio of 0.55; read as D e_dot it would be 5.5),
and the continuous integral gain is I / dt. There is no derivative kick: e_{-1} = e_0.

Errors are reference minus pose in the earth frame, e = [x, y, z, (phi,) theta, psi]_ref - eta.
The horizontal error is rotated into the body frame by the heading psi (surge, sway); the
depth error drives heave (body z ~ earth z at small pitch); the roll and pitch errors drive
tau_p and tau_q and the heading error, wrapped to [-pi, pi), drives tau_r; a DOF the vehicle
does not command has no loop. The integral and difference act on these
body-axis errors. Signs (NED, Fossen): positive tau_w pushes down and increases the depth z,
positive tau_q is nose-up and increases theta, positive tau_r increases psi, so positive gains
on ref - pose are stabilising.

Gains derived from the vehicle (`derived_gains`; a gain a scenario leaves out or states as
`vehicle`). Each commanded DOF i is taken alone and linear about rest: the diagonal effective
inertia m_i = (M_RB + M_A)_ii [kg, kg m^2], the linear damping d_i = (D_L)_ii [N s/m,
N m s/rad] and the hydrostatic stiffness k_i [N m/rad] (roll h_T, pitch h_L; zero in the
other DOFs), m_i e'' + d_i e' + k_i e = tau. The continuous PID places the closed loop's
three poles at a pair of natural frequency omega and damping ratio zeta and a real integral
pole at omega / n_i:

    (m_i s^3 + (d_i + Kd) s^2 + (k_i + Kp) s + Ki) = m_i (s^2 + 2 zeta omega s + omega^2)
                                                        (s + omega / n_i),
    Kd = m_i (2 zeta omega + omega / n_i) - d_i,   Kp = m_i (omega^2 + 2 zeta omega^2 / n_i)
    - k_i,   Ki = m_i omega^3 / n_i,

with Kp or Kd that would be negative set to 0 (the vehicle's own stiffness or damping
already exceeds the placement's; the polynomial's coefficients only grow, which keeps
Routh's condition (d_i + Kd)(k_i + Kp) > m_i Ki). One bandwidth for every DOF, as fast as
the actuators and the sampling allow:

    omega = min(lag_fraction * omega_lag, sample_fraction / dt),

omega_lag [rad/s] the slowest thruster rpm lag's natural frequency (sqrt(a0)), dt the
control period [s]. The default `GainRule`: zeta = 0.7, the integral pole 5x slower than
omega, omega at a quarter of the lag (its phase there below ~26 deg for lag damping ratios
0.75-0.9) and omega dt <= 0.05. Stability alone would allow a larger omega dt (the
first-difference D term's Kd dt / m_i = (2 zeta + 1 / n_i) omega dt is 0.08 here, against
PidConfig's caveat of ~1.8 on a pure inertia); the bound is set by measurement noise, which
the first difference passes into the force as ~sqrt(2) (Kd / dt) sigma: in the BlueROV2
docking (configs/bluerov2_docking.yaml, the paper's navigation noise) omega dt = 0.2 drove
the thrusters with ~16 N rms of noise, saturating them and rolling the vehicle by 10 deg,
0.05 flew level (< 5 deg) and docked. The discrete gains are P = Kp, I = Ki dt, D = Kd / dt.
Only mass, damping, stiffness, lag and dt enter: nothing of the vehicle is written in code.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from uuv_casadi.config import FieldError, require
from uuv_casadi.controller.interface import Command, InProcess, Measurement, Reference, StepSpec
from uuv_casadi.discretisation.hold import Hold
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import admissible
from uuv_casadi.frames import earth_to_heading_xy, wrap_angle
from uuv_casadi.model.derived import max_generalised_force
from uuv_casadi.model.dynamics import mass_matrix
from uuv_casadi.model.layout import ETA, ControlLayout
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import control_layout

#: The error that drives each DOF's loop, by DOF index (surge .. yaw): its PidConfig gain.
AXES = ("x", "y", "z", "phi", "theta", "psi")
_AXIS_OF_DOF = AXES


@dataclass(frozen=True)
class PidGains:
    """Discrete gains of one loop: p [N/m or N m/rad], i and d per step (see module docstring)."""

    p: float
    i: float
    d: float

    def __post_init__(self) -> None:
        for name in ("p", "i", "d"):
            value = getattr(self, name)
            require(math.isfinite(value) and value >= 0, name, f"expected a gain >= 0, got {value}")

    def continuous(self, dt: float) -> tuple[float, float, float]:
        """Equivalent continuous (Kp, Ki, Kd) at control period dt (s): (P, I / dt, D dt)."""
        return self.p, self.i / dt, self.d * dt


@dataclass(frozen=True)
class GainRule:
    """The constants of the gain derivation (module docstring): omega at `lag_fraction` of
    the slowest thruster lag's natural frequency and at most `sample_fraction` / dt [rad/s],
    damping ratio `damping_ratio` of the dominant pair, integral pole `integral_ratio` times
    slower than omega."""

    lag_fraction: float = 0.25
    sample_fraction: float = 0.05
    damping_ratio: float = 0.7
    integral_ratio: float = 5.0

    def __post_init__(self) -> None:
        require(0 < self.lag_fraction <= 1, "lag_fraction", "expected 0 < lag_fraction <= 1")
        require(0 < self.sample_fraction <= 1, "sample_fraction", "expected 0 < fraction <= 1")
        require(0 < self.damping_ratio <= 2, "damping_ratio", "expected 0 < zeta <= 2")
        require(self.integral_ratio >= 1, "integral_ratio", "expected a ratio >= 1")

    def bandwidth(self, vehicle: VehicleParams, dt: float) -> float:
        """omega = min(lag_fraction * omega_lag, sample_fraction / dt) [rad/s]."""
        omega_lag = min(lag.natural_frequency_rad_s for lag in vehicle.thrusters.lags)
        return min(self.lag_fraction * omega_lag, self.sample_fraction / dt)


def dof_plant(vehicle: VehicleParams, dof: int) -> tuple[float, float, float]:
    """(m_i, d_i, k_i) of DOF `dof` (0..5) taken alone about rest: the diagonal of
    M_RB + M_A [kg, kg m^2], of D_L [N s/m, N m s/rad] and the restoring stiffness
    [N m/rad] (roll h_T, pitch h_L, else 0)."""
    m = float(mass_matrix(vehicle)[dof, dof])
    d = float(vehicle.linear_damping_matrix_array[dof, dof])
    _, _, h_t, h_l = vehicle.restoring_arms()
    k = {3: h_t, 4: h_l}.get(dof, 0.0)
    return m, d, float(k)


def derived_gains(
    vehicle: VehicleParams, layout: ControlLayout, dt: float, rule: GainRule = GainRule()
) -> dict[str, PidGains]:
    """The discrete gains of every commanded DOF of `layout` (by PidConfig axis: x, y, z,
    phi, theta, psi) from the vehicle's inertia, damping, stiffness and thruster lag at
    control period dt [s]: the pole placement of the module docstring, P = Kp [N/m, N m/rad],
    I = Ki dt, D = Kd / dt."""
    omega, zeta = rule.bandwidth(vehicle, dt), rule.damping_ratio
    slow = omega / rule.integral_ratio
    gains = {}
    for dof in layout.controlled:
        m, d, k = dof_plant(vehicle, dof)
        kd = max(0.0, m * (2 * zeta * omega + slow) - d)
        kp = max(0.0, m * (omega**2 + 2 * zeta * omega * slow) - k)
        ki = m * slow * omega**2
        gains[_AXIS_OF_DOF[dof]] = PidGains(kp, ki * dt, kd / dt)
    return gains


#: A gain or force limit derived from the vehicle (`PidConfig.for_vehicle`).
Derived = Literal["vehicle"]


@dataclass(frozen=True)
class PidConfig:
    """PID baseline: control period dt (s), gains per axis, anti-windup and force clip.

    Each axis' gains (x, y, z, phi, theta, psi) are either stated, {p, i, d} in the discrete
    form of the module docstring, or `vehicle` (the default, so also when left out): derived
    from the vehicle's inertia, damping, stiffness and thruster lag at this dt by
    `derived_gains` (module docstring: a pole placement at the bandwidth the lag and the
    sampling allow). A DOF the vehicle does not command is never read. The paper scenario
    states the paper's gains (docs/paper.md §8); a scenario layered on it states `vehicle` to
    derive its own.

    `integral_limit` (N or N m) clamps each integral term |I sum e| (anti-windup; None: off).
    `max_force` optionally clips the commanded forces to +-max_force (N, N m, one per
    commanded DOF), or to the vehicle's own largest ones through its allocation
    (`max_force: vehicle`, `model.derived.max_generalised_force`: what `uuv-casadi model
    show` prints, derived rather than copied); the thruster saturation itself is the
    plant's. `for_vehicle` resolves every `vehicle`.

    Caveat: on a pure inertia J the first-difference D loop is stable only while D dt^2 / J
    is small enough; with the paper's theta / psi gains at dt = 0.1 s the linear loop needs
    J > ~4530 kg m^2 (~4380 with 2000 N m s/rad damping). The assumed added inertias of
    models/han2025_uuv.yaml (strip theory) give I_y - M_qdot = 4900 and I_z - N_rdot = 5300,
    inside that margin; a lighter vehicle would oscillate at the Nyquist rate. Derived gains
    keep D dt^2 / J = Kd dt / J <= 0.08 (module docstring).
    """

    dt: float = 0.1
    x: PidGains | Derived = "vehicle"
    y: PidGains | Derived = "vehicle"
    z: PidGains | Derived = "vehicle"
    phi: PidGains | Derived = "vehicle"
    theta: PidGains | Derived = "vehicle"
    psi: PidGains | Derived = "vehicle"
    integral_limit: float | None = None
    max_force: tuple[float, ...] | Derived | None = None

    def __post_init__(self) -> None:
        require(self.dt > 0 and math.isfinite(self.dt), "dt", "expected a positive period (s)")
        if self.integral_limit is not None:
            require(self.integral_limit > 0, "integral_limit", "expected a positive limit")
        if isinstance(self.max_force, tuple):
            require(all(f > 0 for f in self.max_force), "max_force", "expected limits > 0")

    def for_vehicle(self, vehicle: VehicleParams, rule: GainRule = GainRule()) -> PidConfig:
        """This config with every `vehicle` resolved: the gains of each commanded DOF by
        `derived_gains` (at this dt, with `rule`) and `max_force` to the vehicle's largest
        generalised force per commanded DOF [N, N m]. Stated values are kept; the axes the
        vehicle does not command stay as they are."""
        derived = derived_gains(vehicle, control_layout(vehicle), self.dt, rule)
        changes: dict[str, object] = {
            axis: gains for axis, gains in derived.items() if getattr(self, axis) == "vehicle"
        }
        if self.max_force == "vehicle":
            changes["max_force"] = tuple(max_generalised_force(vehicle).values())
        return dataclasses.replace(self, **changes) if changes else self

    def check_for(self, layout: ControlLayout) -> None:
        """Raise `FieldError` (under its field) unless this config fits a vehicle whose
        controller is `layout`: a stated `max_force` has one limit [N, N m] per commanded
        DOF. The scenario and step-test loaders call it, so a file `check` accepts is one
        the PID can be built from."""
        limits = self.max_force
        if isinstance(limits, tuple) and len(limits) != layout.n_inputs:
            raise FieldError(
                "max_force",
                f"expected {layout.n_inputs} limits [N, N m], one per commanded DOF "
                f"({', '.join(layout.input_names)}), got {len(limits)}",
            )

    def gain_vectors(self, layout: ControlLayout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, I, D), one entry per commanded DOF of `layout`; ValueError for a gain or a
        `max_force` still `vehicle` (see `for_vehicle`) or a `max_force` of the wrong
        length."""
        axes = [_AXIS_OF_DOF[dof] for dof in layout.controlled]
        unresolved = [axis for axis in axes if getattr(self, axis) == "vehicle"]
        if unresolved:
            raise ValueError(
                f"controllers.pid.{unresolved[0]}: 'vehicle' gains are resolved by for_vehicle"
            )
        if self.max_force == "vehicle":
            raise ValueError("controllers.pid.max_force: 'vehicle' is resolved by for_vehicle")
        try:
            self.check_for(layout)
        except FieldError as exc:
            raise ValueError(f"controllers.pid.{exc.field}: {exc}") from None
        gains = [getattr(self, axis) for axis in axes]
        p, i, d = (np.array([getattr(g, k) for g in gains]) for k in ("p", "i", "d"))
        return p, i, d


def tracking_error(
    pose: Sequence[float] | np.ndarray, ref: Sequence[float] | np.ndarray, layout: ControlLayout
) -> np.ndarray:
    """Body-axis errors (m, rad), one per commanded DOF, of pose eta (6) vs ref (outputs).

    e_u, e_v = R(psi)^T [x_ref - x, y_ref - y]; e_z = z_ref - z; e_phi, e_theta = ref - pose;
    e_psi = wrap(psi_ref - psi) in [-pi, pi).
    """
    eta, r = np.asarray(pose, dtype=float), np.asarray(ref, dtype=float)
    if eta.shape != (ETA.size,) or r.shape != (layout.n_outputs,):
        raise ValueError(
            f"expected pose (6,) and ref ({layout.n_outputs},), got {eta.shape} and {r.shape}"
        )
    error = np.zeros(ETA.size)
    error[layout.outputs_in_eta] = r - eta[layout.outputs_in_eta]
    e_u, e_v = earth_to_heading_xy(eta[ETA["psi"]], error[ETA["x"]], error[ETA["y"]])
    body = np.array([e_u, e_v, error[ETA["z"]], error[ETA["phi"]], error[ETA["theta"]], 0.0])
    body[5] = wrap_angle(error[ETA["psi"]])
    return body[list(layout.controlled)]


class PidController:
    """One discrete PID loop per commanded DOF -> the commanded forces (N, N m).

    Call `step` once every `config.dt` seconds; `reset` forgets the sum and last error.
    """

    def __init__(self, config: PidConfig, layout: ControlLayout) -> None:
        self.config, self.layout = config, layout
        self._p, self._i, self._d = config.gain_vectors(layout)
        self._yaw = layout.controlled.index(5) if 5 in layout.controlled else None
        self._sum = np.zeros(layout.n_inputs)
        self._prev: np.ndarray | None = None

    def reset(self) -> None:
        self._sum = np.zeros(self.layout.n_inputs)
        self._prev = None

    def state(self) -> tuple[np.ndarray, np.ndarray | None]:
        """The loops' memory (error sum, last error), to `restore` after a bad step."""
        return self._sum.copy(), None if self._prev is None else self._prev.copy()

    def restore(self, state: tuple[np.ndarray, np.ndarray | None]) -> None:
        self._sum, self._prev = state[0].copy(), None if state[1] is None else state[1].copy()

    def step(self, pose_est: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """The commanded forces for the estimated pose eta (6, m and rad) and the reference
        of the layout's outputs (m, rad)."""
        e = tracking_error(pose_est, ref, self.layout)
        diff = e - (e if self._prev is None else self._prev)
        if self._yaw is not None:
            diff[self._yaw] = wrap_angle(diff[self._yaw])
        self._prev = e
        self._sum = self._sum + e
        limit = self.config.integral_limit
        if limit is not None:
            n = self.layout.n_inputs
            bound = np.divide(limit, self._i, out=np.full(n, np.inf), where=self._i > 0)
            self._sum = np.clip(self._sum, -bound, bound)
        tau = self._p * e + self._i * self._sum + self._d * diff
        if self.config.max_force is not None:
            bound = np.asarray(self.config.max_force, dtype=float)
            tau = np.clip(tau, -bound, bound)
        return tau


class PidBaseline(InProcess):
    """The PID as a mission `Controller`: one fixed period, no phases, no solver.

    It acts on the first reference column with the measured pose (the angles the layout
    does not predict at zero); the phase it is given is only reported back (the PID has
    one set of gains). `reconfigure` after a thruster failure is allocation only
    (`InProcess`'s): the PID knows no thrusters, its forces pass through the mission's
    new allocation."""

    def __init__(self, config: PidConfig, layout: ControlLayout) -> None:
        self.pid = PidController(config, layout)
        self.layout = layout
        self._spec = StepSpec(config.dt, 1, Hold.ZOH)
        self.phase = Phase.LONG
        self._failures = 0
        self._last = np.zeros(layout.n_inputs)

    @property
    def next_spec(self) -> StepSpec:
        return self._spec

    @property
    def failures(self) -> int:
        """Steps with a refused pose or target, or a non-finite force (the last command
        held)."""
        return self._failures

    @property
    def periods(self) -> frozenset[float]:
        return frozenset({self._spec.dt})

    @property
    def libraries(self) -> tuple[Path, ...]:
        return ()

    def set_phase(self, phase: Phase) -> None:
        self.phase = phase

    def step(self, measurement: Measurement, reference: Reference) -> Command:
        """The PID on the level pose. A pose or target that breaks the input rule (not
        finite or beyond +-INPUT_LIMIT, `admissible`: the MPC's rule) or a non-finite force
        is a failed step that holds the last good command (zero at first) and leaves the
        loops untouched."""
        started = time.perf_counter()
        eta, target = self.layout.eta_of(measurement.state), reference.pose[:, 0]
        ok = admissible(eta, target)
        if ok:
            saved = self.pid.state()
            tau = self.pid.step(eta, target)
            ok = bool(np.all(np.isfinite(tau)))
            if not ok:
                self.pid.restore(saved)
        if ok:
            self._last = tau
        else:
            self._failures += 1
            tau = self._last.copy()
        solve_ms = (time.perf_counter() - started) * 1e3
        return Command(
            tau_start=tau, tau_end=tau, dt=self._spec.dt, hold=Hold.ZOH, phase=self.phase,
            ok=ok, residual=0.0 if ok else float("inf"), slack=np.zeros(0), solve_ms=solve_ms,
            y_pred=reference.pose[:, :1],
        )  # fmt: skip
