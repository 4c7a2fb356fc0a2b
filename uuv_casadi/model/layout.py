"""Named state layouts: which entry of which state vector is which quantity.

Every state vector in the package is one of these layouts, and every index into one comes
from here, by name:
  RIGID_BODY   the 6-DOF model's [nu; eta] = [u, v, w, p, q, r, x, y, z, phi, theta, psi]
  NAVIGATION   own-ship navigation's [eta; nu]
  CONTROLLER   the paper's roll-free 5-DOF state [u, v, w, q, r, x, y, z, theta, psi]
  `plant_layout(n)` RIGID_BODY + per-thruster rpm and rpm rate (the simulation plant)
  `controller_layout(with_lag)` CONTROLLER + the lagged forces and their rates
Outputs y = [x, y, z, theta, psi] (`POSE_NAMES`); inputs [tau_u, tau_v, tau_w, tau_q,
tau_r] (`INPUT_NAMES`), the generalised forces of `CONTROLLED_DOFS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

NU_NAMES = ("u", "v", "w", "p", "q", "r")
ETA_NAMES = ("x", "y", "z", "phi", "theta", "psi")
POSITION_NAMES = ("x", "y", "z")
#: The controller's outputs: the pose it tracks [m, rad].
POSE_NAMES = ("x", "y", "z", "theta", "psi")
#: The controller's inputs: the commanded generalised forces [N, N m].
INPUT_NAMES = ("tau_u", "tau_v", "tau_w", "tau_q", "tau_r")
FORCE_NAMES = ("X", "Y", "Z", "K", "M", "N")
#: Rows of the 6-DOF force vector the controller commands: X, Y, Z, M, N (roll is passive).
CONTROLLED_DOFS = (0, 1, 2, 4, 5)
N_OUTPUTS = len(POSE_NAMES)
N_INPUTS = len(INPUT_NAMES)


@dataclass(frozen=True)
class StateLayout:
    """The names of a state vector's entries, in order; index arrays by name."""

    names: tuple[str, ...]
    _where: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"duplicate names in {self.names}")
        object.__setattr__(self, "_where", {name: i for i, name in enumerate(self.names)})

    @property
    def size(self) -> int:
        return len(self.names)

    def index(self, names: tuple[str, ...]) -> np.ndarray:
        """Positions of `names` in this layout (raises KeyError for a name it lacks)."""
        try:
            return np.array([self._where[n] for n in names], dtype=int)
        except KeyError as exc:
            raise KeyError(f"{exc.args[0]!r} is not in the layout {self.names}") from None

    def span(self, names: tuple[str, ...]) -> slice:
        """`names` as a slice (they must be contiguous, in order): for symbolic indexing."""
        idx = self.index(names)
        if len(idx) == 0 or np.any(np.diff(idx) != 1):
            raise ValueError(f"{names} are not contiguous in {self.names}")
        return slice(int(idx[0]), int(idx[-1]) + 1)

    @cached_property
    def nu(self) -> np.ndarray:
        return self.index(NU_NAMES)

    @cached_property
    def eta(self) -> np.ndarray:
        return self.index(ETA_NAMES)

    @cached_property
    def position(self) -> np.ndarray:
        return self.index(POSITION_NAMES)

    @cached_property
    def pose(self) -> np.ndarray:
        """The controller's outputs [x, y, z, theta, psi]."""
        return self.index(POSE_NAMES)

    @cached_property
    def controller(self) -> np.ndarray:
        """The controller state [u, v, w, q, r, x, y, z, theta, psi]."""
        return self.index(CONTROLLER.names)

    def __getitem__(self, name: str) -> int:
        """The position of one entry."""
        try:
            return self._where[name]
        except KeyError:
            raise KeyError(f"{name!r} is not in the layout {self.names}") from None


#: A pose eta = [x, y, z, phi, theta, psi] on its own (m, rad).
ETA = StateLayout(ETA_NAMES)
#: The controller's outputs y = [x, y, z, theta, psi] (m, rad), e.g. a reference's rows.
POSE = StateLayout(POSE_NAMES)
RIGID_BODY = StateLayout(NU_NAMES + ETA_NAMES)
NAVIGATION = StateLayout(ETA_NAMES + NU_NAMES)
CONTROLLER = StateLayout(("u", "v", "w", "q", "r", "x", "y", "z", "theta", "psi"))
#: Indices of the reduced (roll-free) 5-DOF model inside the 6-DOF state [nu; eta].
REDUCED_STATES = tuple(int(i) for i in RIGID_BODY.index(CONTROLLER.names))
#: The controller's lag states: the lagged commanded forces and their rates.
LAG_NAMES = tuple(f"lag_{n}" for n in INPUT_NAMES)
LAG_RATE_NAMES = tuple(f"lag_{n}_dot" for n in INPUT_NAMES)


def rpm_names(n_thrusters: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(rpm names, rpm-rate names) of n thrusters, numbered from 1."""
    rpm = tuple(f"rpm_{i + 1}" for i in range(n_thrusters))
    return rpm, tuple(f"rpm_dot_{i + 1}" for i in range(n_thrusters))


def plant_layout(n_thrusters: int) -> StateLayout:
    """The simulation plant's [nu; eta; rpm (n); rpm_dot (n)]."""
    rpm, rate = rpm_names(n_thrusters)
    return StateLayout(RIGID_BODY.names + rpm + rate)


def controller_layout(with_lag: bool) -> StateLayout:
    """The MPC's state: CONTROLLER, plus the lag on the commanded forces (20 states)."""
    return StateLayout(CONTROLLER.names + (LAG_NAMES + LAG_RATE_NAMES if with_lag else ()))
