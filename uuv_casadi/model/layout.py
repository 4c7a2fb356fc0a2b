"""Named state layouts: which entry of which state vector is which quantity.

Every state vector in the package is one of these layouts, and every index into one comes
from here, by name:
  RIGID_BODY   the 6-DOF model's [nu; eta] = [u, v, w, p, q, r, x, y, z, phi, theta, psi]
  NAVIGATION   own-ship navigation's [eta; nu]
  `plant_layout(n)` RIGID_BODY + per-thruster rpm and rpm rate (the simulation plant)
  `ControlLayout`   what one vehicle's controller sees, from the vehicle file's
                    `controlled_dofs` and `predicted_dofs`: its state, outputs, inputs, lag

The controller's state holds the velocities of the *predicted* DOFs, the position and the
angles of the predicted rotations; its outputs are the position and those angles; its
inputs are the generalised forces of the *controlled* DOFs. The paper's vehicle predicts
and controls surge, sway, heave, pitch and yaw (`PAPER_CONTROL`): state
[u, v, w, q, r, x, y, z, theta, psi], outputs [x, y, z, theta, psi], inputs
[tau_u, tau_v, tau_w, tau_q, tau_r].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

NU_NAMES = ("u", "v", "w", "p", "q", "r")
ETA_NAMES = ("x", "y", "z", "phi", "theta", "psi")
POSITION_NAMES = ("x", "y", "z")
FORCE_NAMES = ("X", "Y", "Z", "K", "M", "N")
#: The six degrees of freedom as a vehicle file names them, in Fossen's order.
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: DOFs every controller predicts: the docking tracks the position and the heading.
ALWAYS_PREDICTED = (0, 1, 2, 5)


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

    def __getitem__(self, name: str) -> int:
        """The position of one entry."""
        try:
            return self._where[name]
        except KeyError:
            raise KeyError(f"{name!r} is not in the layout {self.names}") from None


#: A pose eta = [x, y, z, phi, theta, psi] on its own (m, rad).
ETA = StateLayout(ETA_NAMES)
RIGID_BODY = StateLayout(NU_NAMES + ETA_NAMES)
NAVIGATION = StateLayout(ETA_NAMES + NU_NAMES)


@dataclass(frozen=True)
class ControlLayout:
    """Which DOFs one vehicle's controller commands and predicts (indices into
    `DOF_NAMES`), and every layout that follows from that.

    controlled: the DOFs whose generalised force is a controller input.
    predicted:  the DOFs whose motion the prediction model carries (a superset of
                `controlled` and of `ALWAYS_PREDICTED`): a passive DOF in it is predicted
                from the 6-DOF equations' rows but not commanded; a DOF outside it is
                held at zero in the prediction model (the paper's roll).
    """

    controlled: tuple[int, ...]
    predicted: tuple[int, ...]

    def __post_init__(self) -> None:
        for name, dofs in (("controlled", self.controlled), ("predicted", self.predicted)):
            if tuple(sorted(set(dofs))) != tuple(dofs) or not set(dofs) <= set(range(6)):
                raise ValueError(f"{name} DOFs must be distinct indices 0..5 in order: {dofs}")
        if not set(self.controlled) <= set(self.predicted):
            raise ValueError(
                f"every controlled DOF is predicted: {self.controlled} vs {self.predicted}"
            )
        missing = set(ALWAYS_PREDICTED) - set(self.predicted)
        if missing:
            names = ", ".join(DOF_NAMES[d] for d in sorted(missing))
            raise ValueError(f"the docking needs {names} in the prediction model")

    @classmethod
    def from_names(
        cls, controlled: tuple[str, ...], predicted: tuple[str, ...] = ()
    ) -> ControlLayout:
        """From DOF names (`DOF_NAMES`); predicted = controlled + `ALWAYS_PREDICTED` + these."""
        unknown = [n for n in (*controlled, *predicted) if n not in DOF_NAMES]
        if unknown:
            raise ValueError(f"unknown DOF {unknown[0]!r} (expected one of {', '.join(DOF_NAMES)})")
        ctrl = tuple(sorted({DOF_NAMES.index(n) for n in controlled}))
        pred = set(ctrl) | set(ALWAYS_PREDICTED) | {DOF_NAMES.index(n) for n in predicted}
        return cls(ctrl, tuple(sorted(pred)))

    @property
    def passive(self) -> tuple[int, ...]:
        """DOFs the thrusters are not asked to command (predicted or not)."""
        return tuple(d for d in range(6) if d not in self.controlled)

    @property
    def passive_predicted(self) -> tuple[int, ...]:
        return tuple(d for d in self.predicted if d not in self.controlled)

    @cached_property
    def outputs(self) -> StateLayout:
        """y: the position and the predicted rotations' angles [m, rad]; psi (yaw is always
        predicted) is the last."""
        return StateLayout(POSITION_NAMES + tuple(ETA_NAMES[d] for d in self.predicted if d >= 3))

    @cached_property
    def state(self) -> StateLayout:
        """The measured controller state: predicted velocities, then `outputs`."""
        return StateLayout(tuple(NU_NAMES[d] for d in self.predicted) + self.outputs.names)

    @property
    def input_names(self) -> tuple[str, ...]:
        """The commanded generalised forces [N, N m]: tau_<velocity> per controlled DOF."""
        return tuple(f"tau_{NU_NAMES[d]}" for d in self.controlled)

    @property
    def n_inputs(self) -> int:
        return len(self.controlled)

    @property
    def n_outputs(self) -> int:
        return self.outputs.size

    @property
    def lag_names(self) -> tuple[str, ...]:
        """The lag states: the lagged commanded forces, then their rates."""
        return tuple(f"lag_{n}" for n in self.input_names) + tuple(
            f"lag_{n}_dot" for n in self.input_names
        )

    def controller(self, with_lag: bool) -> StateLayout:
        """The MPC's state: `state`, plus the lag on the commanded forces."""
        return StateLayout(self.state.names + (self.lag_names if with_lag else ()))

    @cached_property
    def in_rigid_body(self) -> tuple[int, ...]:
        """Positions of `state` inside the 6-DOF state [nu; eta]."""
        return tuple(int(i) for i in RIGID_BODY.index(self.state.names))

    @cached_property
    def in_navigation(self) -> np.ndarray:
        """Positions of `state` inside own-ship navigation [eta; nu]."""
        return NAVIGATION.index(self.state.names)

    @cached_property
    def outputs_in_eta(self) -> np.ndarray:
        """Positions of the outputs inside a pose eta = [x, y, z, phi, theta, psi]."""
        return ETA.index(self.outputs.names)

    @cached_property
    def outputs_in_state(self) -> np.ndarray:
        """Positions of the outputs inside `state`."""
        return self.state.index(self.outputs.names)

    def eta_of(self, state: np.ndarray) -> np.ndarray:
        """The pose eta (6) of a controller state, with the angles it does not predict at 0."""
        eta = np.zeros(ETA.size)
        eta[self.outputs_in_eta] = np.asarray(state)[self.outputs_in_state]
        return eta

    def describe(self) -> str:
        """e.g. "surge, sway, heave, pitch, yaw controlled; roll held at zero"."""
        parts = [", ".join(DOF_NAMES[d] for d in self.controlled) + " controlled"]
        if self.passive_predicted:
            parts.append(", ".join(DOF_NAMES[d] for d in self.passive_predicted) + " predicted")
        held = [DOF_NAMES[d] for d in range(6) if d not in self.predicted]
        if held:
            parts.append(", ".join(held) + " held at zero")
        return "; ".join(parts)


#: The paper's roll-free controller (docs/paper.md §2): everything but roll, which is held at 0.
PAPER_CONTROL = ControlLayout((0, 1, 2, 4, 5), (0, 1, 2, 4, 5))


def rpm_names(n_thrusters: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(rpm names, rpm-rate names) of n thrusters, numbered from 1."""
    rpm = tuple(f"rpm_{i + 1}" for i in range(n_thrusters))
    return rpm, tuple(f"rpm_dot_{i + 1}" for i in range(n_thrusters))


def plant_layout(n_thrusters: int) -> StateLayout:
    """The simulation plant's [nu; eta; rpm (n); rpm_dot (n)]."""
    rpm, rate = rpm_names(n_thrusters)
    return StateLayout(RIGID_BODY.names + rpm + rate)
