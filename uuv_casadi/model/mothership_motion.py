"""The mother ship's motion: prescribed expressions of time, or drifting with the current.

Poses are eta = [x, y, z, phi, theta, psi] in the NED earth frame (m, rad; z = depth,
positive down); rates are the earth-frame derivatives [x_dot, y_dot, z_dot, 0, 0, psi_dot]
(m/s, rad/s), exact, not finite differences. The mother ship is kept level (phi = theta = 0).

Prescribed motion is written in YAML as expressions of the time t (s), compiled by a safe
`ast` whitelist (numbers, `t`, `pi`, + - * / **, unary signs, parentheses and the functions
sin cos tan exp sqrt radians abs); nothing is ever passed to `eval`.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Protocol, runtime_checkable

import casadi as ca
import numpy as np

from uuv_casadi.buffered import BufferedCall
from uuv_casadi.config import FieldError, require, require_tagged_block

MAX_EXPRESSION_CHARS = 1000
MAX_CHECK_POINTS = 200_000  # times at which `check_span` evaluates an expression
_FUNCTIONS: dict[str, tuple[Callable[[Any], Any], Callable[[Any], Any]]] = {
    # name: (numpy version, CasADi version)
    "sin": (np.sin, ca.sin),
    "cos": (np.cos, ca.cos),
    "tan": (np.tan, ca.tan),
    "exp": (np.exp, ca.exp),
    "sqrt": (np.sqrt, ca.sqrt),
    "radians": (np.radians, lambda a: a * (math.pi / 180.0)),
    "abs": (np.abs, ca.fabs),
}
_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
_UNARY = {ast.USub: lambda a: -a, ast.UAdd: lambda a: +a}
_Node = Callable[[Any, int], Any]  # (t, backend index: 0 numpy, 1 CasADi) -> value


def _build(node: ast.AST) -> _Node:
    """Turn a whitelisted AST node into a closure; raise ValueError for anything else."""
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, int | float):
            raise ValueError(f"constant {node.value!r} is not allowed (only real numbers)")
        try:
            value = float(node.value)
        except OverflowError:
            raise ValueError("number too large") from None
        return lambda t, b: np.float64(value) if b == 0 else ca.SX(value)
    if isinstance(node, ast.Name):
        if node.id == "t":
            return lambda t, b: t
        if node.id == "pi":
            return lambda t, b: np.float64(math.pi) if b == 0 else ca.SX(math.pi)
        raise ValueError(f"name {node.id!r} is not allowed (only t and pi)")
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        op, left, right = _BINARY[type(node.op)], _build(node.left), _build(node.right)
        return lambda t, b: op(left(t, b), right(t, b))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        uop, operand = _UNARY[type(node.op)], _build(node.operand)
        return lambda t, b: uop(operand(t, b))
    if isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in _FUNCTIONS:
            what = ast.unparse(node.func)
            raise ValueError(f"call of {what!r} is not allowed (only {', '.join(_FUNCTIONS)})")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise ValueError(f"{name}() takes exactly one plain argument")
        funcs, arg = _FUNCTIONS[name], _build(node.args[0])
        return lambda t, b: funcs[b](arg(t, b))
    if isinstance(node, ast.BinOp | ast.UnaryOp):
        raise ValueError(f"operator in {ast.unparse(node)!r} is not allowed (only + - * / **)")
    kind = "attribute access" if isinstance(node, ast.Attribute) else type(node).__name__
    raise ValueError(f"{kind} is not allowed (in {ast.unparse(node)!r})")


class MotionExpression:
    """A compiled expression f(t) of time t (s): numpy-vectorised values and exact df/dt."""

    def __init__(self, source: str) -> None:
        if not isinstance(source, str):
            raise ValueError(f"expected an expression string, got {source!r}")
        if len(source) > MAX_EXPRESSION_CHARS:
            raise ValueError(f"expression longer than {MAX_EXPRESSION_CHARS} characters")
        try:
            tree = ast.parse(source.strip(), mode="eval")
        except SyntaxError as exc:
            raise ValueError(f"not a valid expression ({exc.msg})") from None
        except (RecursionError, MemoryError):
            raise ValueError("expression nested too deeply") from None
        self.source = source
        try:
            self._node = _build(tree.body)
            t = ca.SX.sym("t")
            self.sx = ca.SX(self._node(t, 1))  # the expression in the CasADi symbol `self.t_sx`
            self.t_sx = t
            self._rate = ca.Function("rate", [t], [ca.jacobian(self.sx, t)])
            self(0.0)  # value and rate must be finite at the start
            self.derivative(0.0)
        except (RecursionError, MemoryError):
            raise ValueError("expression nested too deeply") from None

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """f(t), elementwise, with the shape of t."""
        tt = np.asarray(t, dtype=float)
        with np.errstate(all="ignore"):
            value = self._node(tt, 0) + np.zeros_like(tt)
        return self._finite(value, tt, "value")

    def symbolic(self, t: ca.SX) -> ca.SX:
        """f(t) as a CasADi expression of the symbol t."""
        return ca.SX(self._node(t, 1))

    def derivative(self, t: float | np.ndarray) -> np.ndarray:
        """df/dt(t), exact (CasADi symbolic differentiation), with the shape of t."""
        tt = np.asarray(t, dtype=float)
        value = np.asarray(self._rate(ca.DM(tt.reshape(1, -1)))).reshape(tt.shape)
        return self._finite(value, tt, "time derivative")

    def _finite(self, value: np.ndarray, tt: np.ndarray, what: str) -> np.ndarray:
        bad = ~np.isfinite(value)
        if np.any(bad):
            when = float(np.broadcast_to(tt, bad.shape)[bad][0])
            raise ValueError(f"{what} of {self.source!r} is not finite at t = {when:g} s")
        return value

    def __repr__(self) -> str:
        return f"MotionExpression({self.source!r})"

    def __reduce__(self) -> tuple[type, tuple[str]]:
        return MotionExpression, (self.source,)  # closures do not pickle: recompile


@runtime_checkable
class MothershipTrajectory(Protocol):
    """The mother ship's pose and earth-frame rates at time t (s); see the module docstring.

    Implementations provide the vectorised `poses` / `velocities` (shape (len(times), 6));
    the scalar `pose` / `velocity` (shape (6,)) are derived from them.
    """

    def poses(self, times: np.ndarray) -> np.ndarray: ...

    def velocities(self, times: np.ndarray) -> np.ndarray: ...

    def pose(self, t: float) -> np.ndarray:
        """[x, y, z, phi = 0, theta = 0, psi] at t (m, rad)."""
        return self.poses(np.array([float(t)]))[0]

    def velocity(self, t: float) -> np.ndarray:
        """[x_dot, y_dot, z_dot, 0, 0, psi_dot] at t (m/s, rad/s)."""
        return self.velocities(np.array([float(t)]))[0]


@dataclass(frozen=True)
class SinusoidalHeave:
    """A heave law in numbers: z(t) = mean_depth_m - amplitude_m sin(2 pi t / period_s
    + phase_rad) [m, depth positive down], the paper's form (12 - sin(0.008 t + 300) is
    mean 12, amplitude 1, period 2 pi / 0.008, phase 300). A prescribed motion's `z` may be
    one instead of an expression."""

    mean_depth_m: float
    amplitude_m: float
    period_s: float
    phase_rad: float

    def __post_init__(self) -> None:
        for name in ("mean_depth_m", "amplitude_m", "phase_rad"):
            require(math.isfinite(getattr(self, name)), name, "expected a finite number")
        require(
            self.period_s > 0 and math.isfinite(self.period_s),
            "period_s",
            "expected a positive period (s)",
        )

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """z(t) [m], elementwise."""
        tt = np.asarray(t, dtype=float)
        return self.mean_depth_m - self.amplitude_m * np.sin(
            2.0 * math.pi * tt / self.period_s + self.phase_rad
        )

    def symbolic(self, t: ca.SX) -> ca.SX:
        """z(t) as a CasADi expression of the symbol t (the same operations as `__call__`)."""
        return self.mean_depth_m - self.amplitude_m * ca.sin(
            2.0 * math.pi * t / self.period_s + self.phase_rad
        )

    def derivative(self, t: float | np.ndarray) -> np.ndarray:
        """dz/dt(t) [m/s], elementwise."""
        tt = np.asarray(t, dtype=float)
        omega = 2.0 * math.pi / self.period_s
        return -self.amplitude_m * omega * np.cos(omega * tt + self.phase_rad)


class TimeFunction(Protocol):
    """f(t) and df/dt(t), elementwise over an array of times [s]."""

    def __call__(self, t: float | np.ndarray) -> np.ndarray: ...

    def symbolic(self, t: ca.SX) -> ca.SX: ...

    def derivative(self, t: float | np.ndarray) -> np.ndarray: ...


def _stack(x: np.ndarray, y: np.ndarray, z: np.ndarray, psi: np.ndarray) -> np.ndarray:
    zero = np.zeros_like(x)
    return np.stack([x, y, z, zero, zero, psi], axis=-1)


class PrescribedTrajectory(MothershipTrajectory):
    """x(t), y(t), z(t), psi(t) given by compiled expressions (or a heave law for z).

    Poses are evaluated by one CasADi Function of t (all four axes), mapped over each
    batch size the caller uses and called on preallocated buffers: the simulation asks
    for a control period's poses at once, thousands of times per run. A batch with a
    non-finite value is re-evaluated axis by axis for the error naming axis and time."""

    def __init__(
        self, x: TimeFunction, y: TimeFunction, z: TimeFunction, psi: TimeFunction
    ) -> None:
        self._axes = (x, y, z, psi)
        t = ca.SX.sym("t")
        self._pose = ca.Function(
            "mothership_pose", [t], [ca.vertcat(*(f.symbolic(t) for f in self._axes))]
        )
        self._batches: dict[int, BufferedCall] = {}

    def poses(self, times: np.ndarray) -> np.ndarray:
        tt = np.asarray(times, dtype=float).reshape(-1)
        n = len(tt)
        call = self._batches.get(n)
        if call is None:
            call = self._batches[n] = BufferedCall(self._pose.map(n))
        xyzpsi = call(i0=tt)["o0"].reshape(n, 4)
        if not np.isfinite(xyzpsi).all():
            return _stack(*(f(tt) for f in self._axes))  # raises, naming the axis
        out = np.zeros((n, 6))
        out[:, :3] = xyzpsi[:, :3]
        out[:, 5] = xyzpsi[:, 3]
        return out

    def velocities(self, times: np.ndarray) -> np.ndarray:
        tt = np.asarray(times, dtype=float).reshape(-1)
        return _stack(*(f.derivative(tt) for f in self._axes))


@dataclass(frozen=True)
class PrescribedMotion:
    """Mother-ship motion as expressions of t (s): x, y, z = depth (m), psi (rad); z may
    instead be a `SinusoidalHeave` (a mapping with its four numbers).

    Write degrees as ``radians(...)``. The defaults are docs/paper.md §8 (Han et al. 2025,
    §5.1, signs restored): they reproduce the stated start (5, 5, 13 m depth), heading 0.
    The 300 in the depth law is in radians: sin(300) = -0.99976, so z(0) = 12.99976 m ~ 13 m
    (read as degrees, sin(300 deg) = -0.866 would start at 12.87 m), and z_dot(0) =
    -0.008 cos(300) = +1.8e-4 m/s: the ship starts near the deep end of its +-1 m,
    785 s (2 pi / 0.008) heave.
    """

    x: str = "5 + 0.0082*t + 0.000006*t**2"
    y: str = "5 + 0.0082*t + 0.000006*t**2"
    z: str | SinusoidalHeave = "12 - sin(0.008*t + 300)"
    psi: str = "radians(0.23*t)"
    _compiled: tuple[TimeFunction, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        compiled: list[TimeFunction] = []
        for name in ("x", "y", "z", "psi"):
            law = getattr(self, name)
            if isinstance(law, SinusoidalHeave) and name == "z":
                compiled.append(law)
                continue
            try:
                compiled.append(MotionExpression(law))
            except ValueError as exc:
                raise FieldError(name, str(exc)) from None
        object.__setattr__(self, "_compiled", tuple(compiled))

    def trajectory(self) -> PrescribedTrajectory:
        return PrescribedTrajectory(*self._compiled)

    def check_span(self, t_end: float, step: float) -> None:
        """Raise `FieldError` naming the axis if a value or rate is not finite somewhere on
        the grid 0, step, .., t_end [s] (so a run never meets it midway)."""
        step = max(step, t_end / MAX_CHECK_POINTS)  # a day at 1 ms would be 86 M points
        times = np.arange(0.0, t_end + step, step)
        for name, law in zip(("x", "y", "z", "psi"), self._compiled, strict=True):
            try:
                law(times)
                law.derivative(times)
            except ValueError as exc:
                raise FieldError(name, str(exc)) from None


class DriftingTrajectory(MothershipTrajectory):
    """Drift with a constant current, own way through the water on a steady turn, and a
    sinusoidal depth oscillation (closed form; see `DriftingMotion`)."""

    def __init__(self, motion: DriftingMotion, current_ned: np.ndarray) -> None:
        current = np.asarray(current_ned, dtype=float).reshape(-1)
        if current.shape not in ((2,), (3,)) or not np.all(np.isfinite(current)):
            raise ValueError(f"expected a finite NED current [n, e(, d)] (m/s), got {current}")
        self._m = motion
        self._v = current[:2]
        self._psi0 = math.radians(motion.heading_deg)
        self._r = math.radians(motion.turn_rate_deg_s)

    def _phase(self, tt: np.ndarray) -> np.ndarray:
        return 2.0 * math.pi * tt / self._m.period_s + self._m.phase_rad

    def _way(self, tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance made good through the water [m] north and east since t = 0: the
        integral of U [cos, sin](psi0 + r t), the chord 2 U sin(r t / 2) / r along the
        mean heading psi0 + r t / 2 (exact, and well conditioned as r -> 0)."""
        u, psi0, r = self._m.speed_m_s, self._psi0, self._r
        chord = u * tt * np.sinc(r * tt / (2.0 * math.pi))  # 2 u sin(r t / 2) / r, any r
        mid = psi0 + r * tt / 2.0
        return chord * np.cos(mid), chord * np.sin(mid)

    def poses(self, times: np.ndarray) -> np.ndarray:
        tt, m = np.asarray(times, dtype=float).reshape(-1), self._m
        z = m.mean_depth_m + m.amplitude_m * np.sin(self._phase(tt))
        psi = self._psi0 + self._r * tt
        north, east = self._way(tt)
        x = m.start_m[0] + self._v[0] * tt + north
        return _stack(x, m.start_m[1] + self._v[1] * tt + east, z, psi)

    def velocities(self, times: np.ndarray) -> np.ndarray:
        tt, m = np.asarray(times, dtype=float).reshape(-1), self._m
        z_dot = m.amplitude_m * 2.0 * math.pi / m.period_s * np.cos(self._phase(tt))
        psi = self._psi0 + self._r * tt
        x_dot = self._v[0] + m.speed_m_s * np.cos(psi)
        y_dot = self._v[1] + m.speed_m_s * np.sin(psi)
        return _stack(x_dot, y_dot, z_dot, np.full_like(tt, self._r))


@dataclass(frozen=True)
class DriftingMotion:
    """Mother ship drifting with the current, making way through the water on a steady turn,
    heaving about a mean depth.

    psi = heading_deg + turn_rate_deg_s t; the horizontal velocity is the current plus
    speed_m_s along psi, so x, y = start_m + v_current[n, e] t + the integral of
    speed_m_s [cos psi, sin psi] (m, closed form); z = mean_depth_m + amplitude_m
    sin(2 pi t / period_s + phase_rad) (m). A vertical current component is ignored: the
    buoyancy control holds the mean depth. The default ship has no way on and does not turn;
    its depth law copies the paper's 12 - sin(0.008 t + 300) (docs/paper.md §8): period
    2 pi / 0.008 s, phase (300 + pi) mod 2 pi.
    """

    start_m: tuple[float, float] = (5.0, 5.0)
    mean_depth_m: float = 12.0
    amplitude_m: float = 1.0
    period_s: float = 2.0 * math.pi / 0.008
    phase_rad: float = math.fmod(300.0 + math.pi, 2.0 * math.pi)
    heading_deg: float = 0.0
    speed_m_s: float = 0.0
    turn_rate_deg_s: float = 0.0

    def __post_init__(self) -> None:
        require(all(map(math.isfinite, self.start_m)), "start_m", "expected finite [x, y] (m)")
        require(
            0 <= self.speed_m_s <= 5.0,
            "speed_m_s",
            f"expected a speed through the water in [0, 5] m/s, got {self.speed_m_s}",
        )
        require(
            abs(self.turn_rate_deg_s) <= 10.0,
            "turn_rate_deg_s",
            f"expected a turn rate in [-10, 10] deg/s, got {self.turn_rate_deg_s}",
        )
        require(
            0 <= self.amplitude_m <= self.mean_depth_m,
            "amplitude_m",
            f"expected 0 <= amplitude <= mean_depth_m (stays submerged), got {self.amplitude_m}",
        )
        require(
            self.period_s > 0 and math.isfinite(self.period_s),
            "period_s",
            "expected a positive period (s)",
        )
        for name in ("mean_depth_m", "phase_rad", "heading_deg"):
            require(math.isfinite(getattr(self, name)), name, "expected a finite number")

    def trajectory(self, current_ned: np.ndarray) -> DriftingTrajectory:
        return DriftingTrajectory(self, current_ned)


class MotionKind(str, Enum):
    """PRESCRIBED: expressions of t (`PrescribedMotion`); DRIFTING: with the current, heaving
    (`DriftingMotion`). The member's value is also the name of its block in the YAML."""

    PRESCRIBED = "prescribed"
    DRIFTING = "drifting"


@dataclass(frozen=True)
class MothershipMotionConfig:
    """Which motion the mother ship follows; only the block named by `kind` may be given."""

    kind: MotionKind = MotionKind.PRESCRIBED
    prescribed: PrescribedMotion | None = None
    drifting: DriftingMotion | None = None

    def __post_init__(self) -> None:
        require_tagged_block(self, MotionKind)

    def check_span(self, t_end: float, step: float) -> None:
        """Prescribed motion: finite over [0, t_end] (`PrescribedMotion.check_span`)."""
        if self.kind is MotionKind.PRESCRIBED:
            assert self.prescribed is not None
            try:
                self.prescribed.check_span(t_end, step)
            except FieldError as exc:
                raise FieldError(f"prescribed.{exc.field}", str(exc)) from None

    def build(self, current_ned: np.ndarray) -> MothershipTrajectory:
        """The trajectory; `current_ned` (m/s, NED) moves only a drifting mother ship."""
        if self.kind is MotionKind.DRIFTING:
            assert self.drifting is not None
            return self.drifting.trajectory(current_ned)
        assert self.prescribed is not None
        return self.prescribed.trajectory()
