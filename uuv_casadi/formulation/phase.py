"""Per-phase MPC specification (`PhaseSpec`) and the controller section of a scenario YAML."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

from uuv_casadi.config import require, require_range
from uuv_casadi.discretisation.hold import Hold, Method
from uuv_casadi.formulation.weights import ResolvedWeights, Weights
from uuv_casadi.model.dynamics import Restoring
from uuv_casadi.model.layout import DOF_NAMES, ControlLayout

_ROLL, _PITCH = DOF_NAMES.index("roll"), DOF_NAMES.index("pitch")

#: Largest prediction horizon and number of moves a phase may have (build time and memory).
MAX_HORIZON = 300
MAX_MOVES = 20
#: `exact_substeps`' default: the former RK4 discretisation's substeps, a key old files
#: may state; unused since 2026-12-25 (`discretisation.split_exponential`).
EXACT_SUBSTEPS_UNUSED = 8


class Phase(str, Enum):
    """The docking phases, each with its own MPC: LONG (stage 1, acoustic guidance) and
    SHORT (stage 2, optical guidance)."""

    LONG = "long"
    SHORT = "short"


class PredictionModel(str, Enum):
    """IMPROVED: the paper's proposed model (thruster lag + QLPV restoring terms);
    TRADITIONAL: no lag, restoring terms dropped."""

    IMPROVED = "improved"
    TRADITIONAL = "traditional"


class Scheduling(str, Enum):
    """FROZEN: A(p), B(p) at the measured state for the whole horizon (the paper).

    Re-scheduling along the previous prediction ('trajectory') is not implemented: it needs
    one discretisation per prediction step and an O(Np^2) condensing.
    """

    FROZEN = "frozen"


class QpSolver(str, Enum):
    """DAQP: dense active-set on the condensed QP (links the wheel's libdaqpstat.a).
    QRQP: CasADi's own active-set solver, generated C with nothing to link."""

    DAQP = "daqp"
    QRQP = "qrqp"


@dataclass(frozen=True)
class ConstraintSpec:
    """Constraint set of one phase. `None` switches a constraint off.

    thrust: hard per-thruster limits lower_i <= T_i <= upper_i over every move.
    Soft (shared slack per family, so the QP is always feasible; the families are
    `formulation.soft_constraints`):
    depth_margin_m: depth <= depth_limit - margin over the horizon (stay above the ship);
    pitch_max_deg: |theta| <= pitch_max; roll_max_deg: |phi| <= roll_max (a vehicle that
    predicts roll); heading_error_max_deg: |psi - psi_ms| <= max;
    cone_half_angle_deg: the docking-fork cone, in the mother ship's frame, with its apex
    `cone_apex_offset_m` ahead of the docking point (docs/paper.md §7, apex moved ahead so the
    docking point itself lies strictly inside).
    """

    thrust: bool = True
    depth_margin_m: float | None = 0.0
    pitch_max_deg: float | None = 5.0
    roll_max_deg: float | None = None
    heading_error_max_deg: float | None = None
    cone_half_angle_deg: float | None = None
    cone_apex_offset_m: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "pitch_max_deg",
            "roll_max_deg",
            "heading_error_max_deg",
            "cone_half_angle_deg",
        ):
            value = getattr(self, name)
            require(
                value is None or 0 < value < 90, name, f"expected an angle in (0, 90), got {value}"
            )
        require(self.cone_apex_offset_m >= 0, "cone_apex_offset_m", "expected a distance >= 0")
        require(
            self.depth_margin_m is None or self.depth_margin_m >= 0,
            "depth_margin_m",
            f"expected a margin >= 0 m or null, got {self.depth_margin_m}",
        )


@dataclass(frozen=True)
class PhaseSpec:
    """One docking phase's MPC: step, hold, horizon Np, moves Nc, weights, constraints, solver.

    Cost: sum_k (y_k - r_k)' Q (y_k - r_k) + dU' R dU + slack_weight |eps|^2
    + slack_linear_weight sum(eps), y the vehicle's outputs (`ControlLayout.outputs`, for the
    paper's vehicle [x, y, z, theta, psi]) [m, rad], dU the moves [N, N m]; Q and R diagonal,
    from `weights` (Bryson's rule by default, scaled to the vehicle: `formulation.weights`).
    Output constraints are imposed every `constraint_stride`-th prediction step (and at
    the last); the thrust limits on every move. `disturbance_gain` g in (0, 1] low-passes the
    incremental model's one-step residual (1 = the paper; see formulation/qp.py).
    `discretisation`: `series` (the paper's truncated series) or `exact` (the matrix
    exponential, `discretisation.split_exponential`); `exact_substeps` is accepted from
    older files and unused (a deprecation note at load).
    """

    dt: float
    hold: Hold
    discretisation: Method = Method.SERIES
    horizon: int = 30
    moves: int = 4
    weights: Weights = field(default_factory=Weights)
    slack_weight: float = 0.01
    slack_linear_weight: float = 0.0
    scheduling: Scheduling = Scheduling.FROZEN
    solver: QpSolver = QpSolver.DAQP
    exact_substeps: int = EXACT_SUBSTEPS_UNUSED
    constraint_stride: int = 1
    disturbance_gain: float = 1.0
    constraints: ConstraintSpec = field(default_factory=ConstraintSpec)

    def __post_init__(self) -> None:
        require(self.dt > 0 and math.isfinite(self.dt), "dt", f"expected dt > 0 s, got {self.dt}")
        require_range(self.dt, "dt", 1e-3, 10.0, " s")
        require(self.horizon >= 1, "horizon", f"expected Np >= 1, got {self.horizon}")
        require(
            self.horizon <= MAX_HORIZON,
            "horizon",
            f"expected Np <= {MAX_HORIZON} (the condensed QP grows as Np^2), got {self.horizon}",
        )
        require(
            1 <= self.moves <= self.horizon,
            "moves",
            f"expected 1 <= Nc <= Np = {self.horizon}, got Nc = {self.moves}",
        )
        require(self.moves <= MAX_MOVES, "moves", f"expected Nc <= {MAX_MOVES}, got {self.moves}")
        require(self.slack_weight > 0, "slack_weight", "expected rho > 0")
        require(self.slack_linear_weight >= 0, "slack_linear_weight", "expected >= 0")
        require(1 <= self.exact_substeps <= 64, "exact_substeps", "expected 1 <= substeps <= 64")
        for name in ("slack_weight", "slack_linear_weight"):
            require_range(getattr(self, name), name, 0.0, 1e12)
        require(
            0 < self.disturbance_gain <= 1,
            "disturbance_gain",
            f"expected a gain in (0, 1], got {self.disturbance_gain}",
        )
        require(
            1 <= self.constraint_stride <= self.horizon,
            "constraint_stride",
            f"expected 1 <= stride <= Np = {self.horizon}, got {self.constraint_stride}",
        )

    def resolved_weights(
        self, control: ControlLayout, authority: Sequence[float]
    ) -> ResolvedWeights:
        """The cost's numbers for the controller `control` with inputs of this `authority`
        [N, N m] (`Weights.resolve`): where the file states none, the acceptable error of a
        *commanded* roll or pitch is the phase's limit on it; a passive one the controller
        only predicts keeps the default (weighting it at its limit trades the commanded
        DOFs' tracking for an angle no input drives directly)."""
        limits = {
            "phi": self.constraints.roll_max_deg if _ROLL in control.controlled else None,
            "theta": self.constraints.pitch_max_deg if _PITCH in control.controlled else None,
        }
        return self.weights.resolve(control.outputs.names, authority, limits)


@dataclass(frozen=True)
class MpcConfig:
    """The MPC: prediction model (the improved one's restoring terms factored as
    `restoring`) and one `PhaseSpec` per docking phase."""

    model: PredictionModel = PredictionModel.IMPROVED
    restoring: Restoring = Restoring.SINC
    phases: dict[Phase, PhaseSpec] = field(default_factory=dict)

    def __post_init__(self) -> None:
        require(len(self.phases) > 0, "phases", "expected at least one phase")

    @property
    def with_lag(self) -> bool:
        return self.model is PredictionModel.IMPROVED

    @property
    def restoring_variant(self) -> Restoring:
        return self.restoring if self.model is PredictionModel.IMPROVED else Restoring.NONE
