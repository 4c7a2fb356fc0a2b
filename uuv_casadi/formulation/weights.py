"""The MPC's cost weights as a scenario states them: by Bryson's rule, or as raw numbers.

The cost of a phase is sum_k (y_k - r_k)' Q (y_k - r_k) + dU' R dU + slack terms
(`PhaseSpec`), with Q = diag(output weights) on the outputs [m, rad] and R = diag(move
weights) on the moves dU [N, N m]. Raw numbers carry the units of the vehicle they were
tuned for: the paper's r_w = 0.0007 1/N^2 is 400x too small for a vehicle with 40 N
thrusters. Bryson's rule (Bryson & Ho, *Applied Optimal Control*, 1975, §5.4) states them
in the units a user thinks in instead:

    Q_ii = 1 / e_i^2          e_i: the acceptable error of output i [m; deg in the file]
    R_jj = 1 / (f F_j)^2      F_j: the authority of input j, the largest generalised force
                              the allocation reaches in both directions [N, N m]
                              (`model.derived.largest_force`, what `model show` prints);
                              f: the acceptable move per step, as a fraction of it

so each term of the cost is 1 when its signal reaches what is acceptable, and a vehicle's
weights follow its own thrusters: each input is normalised by its own authority, so a force
in N is never traded against a moment in N m by a ratio of units.

The paper's raw weights read by this rule: output errors of 1 m (x, y, z), 18.1 deg (theta:
1/sqrt(10) rad) and 8.1 deg (psi: 1/sqrt(50) rad), and an acceptable move of 1/sqrt(0.0007)
= 37.8 N or N m in every input: 3.15 % of its vehicle's surge authority (1200 N), 1.70 % of
its yaw authority (2220 N m). Since one raw number weighs every input alike, no fraction f
reproduces it exactly; the paper scenario states it raw (`kind: raw`).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from uuv_casadi.config import FieldError, require, require_tagged_block

#: Largest weight either form may produce (the QP's data must stay well scaled).
MAX_WEIGHT = 1e12
#: Acceptable roll or pitch error of a phase without a limit on it [deg]: the paper's pitch
#: weight (10 1/rad^2) read by the rule, rounded.
UNLIMITED_ATTITUDE_DEG = 18.0
#: What a raw block that does not fit the vehicle's controller may say instead.
FOLLOW_THE_VEHICLE = "; or weights: {kind: bryson}, which follow the vehicle"


class WeightRule(str, enum.Enum):
    """BRYSON: weights from acceptable errors and moves; RAW: the numbers themselves."""

    BRYSON = "bryson"
    RAW = "raw"


@dataclass(frozen=True)
class AcceptableError:
    """Bryson's acceptable tracking error per output: positions [m], angles [deg]. The
    defaults are the paper's raw output weights read by the rule (module docstring), rounded,
    except roll and pitch: left out, their acceptable error is the phase's own limit on
    them (`roll_max_deg`, `pitch_max_deg`: Bryson's "largest acceptable value"), or
    `UNLIMITED_ATTITUDE_DEG` without one. A vehicle uses the entries of its outputs."""

    x_m: float = 1.0
    y_m: float = 1.0
    z_m: float = 1.0
    phi_deg: float | None = None
    theta_deg: float | None = None
    psi_deg: float = 8.0

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "z_m"):
            value = getattr(self, name)
            require(1e-4 <= value <= 1e4, name, f"expected an error in [1e-4, 1e4] m, got {value}")
        for name in ("phi_deg", "theta_deg", "psi_deg"):
            value = getattr(self, name)
            require(
                value is None or 0.01 <= value <= 180,
                name,
                f"expected an angle in [0.01, 180] deg, got {value}",
            )

    def of(self, output: str, limits_deg: Mapping[str, float | None]) -> float:
        """The acceptable error of output `output` (x .. psi) in SI units [m, rad];
        `limits_deg`: the phase's limit on an angle output [deg], if any."""
        if output in ("x", "y", "z"):
            return getattr(self, f"{output}_m")
        stated = getattr(self, f"{output}_deg")
        if stated is None:
            stated = limits_deg.get(output) or UNLIMITED_ATTITUDE_DEG
        return math.radians(stated)


@dataclass(frozen=True)
class BrysonWeights:
    """Weights by Bryson's rule (module docstring): `acceptable_error` per output and
    `acceptable_move_fraction` f, the acceptable move per step as a fraction of each input's
    authority. The default f is the paper's move weight read against its surge authority."""

    acceptable_error: AcceptableError = field(default_factory=AcceptableError)
    acceptable_move_fraction: float = 0.03

    def __post_init__(self) -> None:
        f = self.acceptable_move_fraction
        require(
            1e-4 <= f <= 10.0,
            "acceptable_move_fraction",
            f"expected a fraction of the authority in [1e-4, 10], got {f}",
        )


@dataclass(frozen=True)
class RawWeights:
    """The weights themselves: one per output [1/m^2, 1/rad^2] and the move weight
    [1/N^2, 1/(N m)^2], one for every input or one per input."""

    outputs: tuple[float, ...]
    move: float | tuple[float, ...]

    def __post_init__(self) -> None:
        require(len(self.outputs) > 0, "outputs", "expected one weight per output")
        require(
            all(0 <= w <= MAX_WEIGHT for w in self.outputs),
            "outputs",
            f"expected weights in [0, {MAX_WEIGHT:g}]",
        )
        moves = self.move if isinstance(self.move, tuple) else (self.move,)
        require(len(moves) > 0, "move", "expected a weight, or one per input")
        require(
            all(0 < w <= MAX_WEIGHT for w in moves),
            "move",
            f"expected weights in (0, {MAX_WEIGHT:g}] (they make the condensed Hessian "
            "positive definite)",
        )


@dataclass(frozen=True)
class Weights:
    """A phase's cost weights; only the block named by `kind` may be given (`bryson` may be
    left out for its defaults)."""

    kind: WeightRule = WeightRule.BRYSON
    bryson: BrysonWeights | None = None
    raw: RawWeights | None = None

    def __post_init__(self) -> None:
        if WeightRule(self.kind) is WeightRule.BRYSON and self.bryson is None:
            object.__setattr__(self, "bryson", BrysonWeights())
        require_tagged_block(self, WeightRule)

    def resolve(
        self,
        outputs: Sequence[str],
        authority: Sequence[float],
        limits_deg: Mapping[str, float | None] | None = None,
    ) -> ResolvedWeights:
        """The numbers for a controller with these `outputs` (x .. psi) and inputs of this
        `authority` [N, N m], under the phase's limits on its angle outputs (`limits_deg`,
        by output name [deg]; `PhaseSpec.resolved_weights`); `FieldError` naming the key
        below `weights` when they do not fit."""
        n_in = len(authority)
        if self.kind is WeightRule.RAW:
            assert self.raw is not None
            if len(self.raw.outputs) != len(outputs):
                raise FieldError(
                    "raw.outputs",
                    f"expected {len(outputs)} weights ({', '.join(outputs)}) for this vehicle, "
                    f"got {len(self.raw.outputs)}{FOLLOW_THE_VEHICLE}",
                )
            move = self.raw.move
            moves = move if isinstance(move, tuple) else (move,) * n_in
            if len(moves) != n_in:
                raise FieldError(
                    "raw.move",
                    f"expected 1 or {n_in} weights, got {len(moves)}{FOLLOW_THE_VEHICLE}",
                )
            return ResolvedWeights(tuple(self.raw.outputs), tuple(moves))
        assert self.bryson is not None
        if any(not (f > 0 and math.isfinite(f)) for f in authority):
            raise FieldError("bryson", f"expected every input's authority > 0 N, got {authority}")
        error = self.bryson.acceptable_error
        q = tuple(1.0 / error.of(name, limits_deg or {}) ** 2 for name in outputs)
        f = self.bryson.acceptable_move_fraction
        r = tuple(1.0 / (f * a) ** 2 for a in authority)
        if max(*q, *r) > MAX_WEIGHT:
            raise FieldError("bryson", f"the weights reach {max(*q, *r):.3g} > {MAX_WEIGHT:g}")
        return ResolvedWeights(q, r)


@dataclass(frozen=True)
class ResolvedWeights:
    """Q's diagonal, one per output [1/m^2, 1/rad^2], and R's, one per input [1/N^2,
    1/(N m)^2]: what the QP is built with."""

    outputs: tuple[float, ...]
    moves: tuple[float, ...]

    def move_diagonal(self, moves: int) -> np.ndarray:
        """R over the stacked moves dU = [du_0; du_1; ...] (input-major within a move)."""
        return np.tile(np.asarray(self.moves, dtype=float), moves)

    def acceptable_moves(self) -> tuple[float, ...]:
        """The move per input that costs 1, 1 / sqrt(R_jj) [N, N m] (for `check`)."""
        return tuple(1.0 / math.sqrt(w) for w in self.moves)
