"""The mission's timeseries: one row per control step (`COLUMNS`), and the run's outcome.

Truth and estimate side by side: the UUV's true state and its navigation estimate, the
true and the estimated mother ship, the reference the controller would have had with
perfect guidance (the true docking point plus the mission's offset, ``ref_*``) and the one
it tracked (its reference's first point, from the estimate, ``trk_*``), the command and the
actual thrust (one column per thruster, named as the vehicle file names it), the solve's
figures, and the true rod tip relative to the fork.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from uuv_casadi.controller.interface import Command
from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.mission.geometry import depth_limit, docking_reference
from uuv_casadi.mission.state_machine import FailureCause, Stage
from uuv_casadi.model.layout import ETA, ETA_NAMES, NAVIGATION, NU_NAMES
from uuv_casadi.model.mothership import MothershipParams
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.plant import PlantModel
from uuv_casadi.model.thrusters import control_layout, thrust_allocation

_HEAD = (
    "t", "phase", "stage",
    "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
    "est_x", "est_y", "est_z", "est_phi", "est_theta", "est_psi",
    "ms_x", "ms_y", "ms_z", "ms_psi", "est_ms_x", "est_ms_y", "est_ms_z", "est_ms_psi",
    "ref_x", "ref_y", "ref_z", "ref_psi", "trk_x", "trk_y", "trk_z", "trk_psi",
)  # fmt: skip
_TAIL = (
    "slack", "solve_ms", "qp_iterations", "solver_ok", "constraint_violation",
    "depth_violation_m",
    "rel_x_m", "rel_y_m", "rel_height_m", "optical_confidence",
)  # fmt: skip


@functools.lru_cache(maxsize=8)
def columns(input_names: tuple[str, ...], thruster_names: tuple[str, ...]) -> tuple[str, ...]:
    """The timeseries columns for a vehicle commanding `input_names` (the commanded
    generalised forces, `ControlLayout.input_names`) with thrusters `thruster_names` (one
    column each, the actual thrust [N], named as the vehicle file names the unit)."""
    return _HEAD + input_names + thruster_names + _TAIL


def thruster_columns(vehicle: VehicleParams, source: str = "the vehicle file") -> tuple[str, ...]:
    """The thrust columns of `vehicle`'s timeseries: its units' names, in the file's order.

    Raises `ConfigError` (naming `source`, the vehicle file, and the unit's key) for a name
    another column of the timeseries already has (a thruster called ``x`` or ``slack``
    would silently overwrite that column) and for one that is empty, has a comma (the MCAP
    log's thrust labels are comma-separated) or a character that does not print."""
    names = tuple(unit.name for unit in vehicle.thrusters.units)
    taken = set(_HEAD) | set(_TAIL) | set(control_layout(vehicle).input_names)
    for i, name in enumerate(names):
        plain_label = bool(name.strip()) and name.isprintable() and "," not in name
        expected = None
        if not plain_label:
            expected = "expected a printable name without a comma"
        elif name in taken:
            expected = "expected a name no other timeseries column has"
        if expected is not None:
            raise ConfigError(source, f"thrusters.units[{i}].name", f"{expected}, got {name!r}")
    return names


def vehicle_columns(vehicle: VehicleParams, source: str = "the vehicle file") -> tuple[str, ...]:
    """The timeseries columns of `vehicle`'s runs (`source`: its file, for the error of
    `thruster_columns`)."""
    return columns(control_layout(vehicle).input_names, thruster_columns(vehicle, source))


_MOTHERSHIP = ("x", "y", "z", "psi")


LOG_BLOCK = 128  # rows finished (derived columns, `on_row`) at a time
_PHASES = list(Phase)
_STAGES = list(Stage)


class TimeseriesLog:
    """The timeseries as preallocated columns, one row per control step.

    `append` stores a step's raw values (a few array writes: the true plant state, own
    navigation, the true and estimated mother ship, the command, the solve's figures, the
    rod tip); `flush` finishes the rows so far in one block, vectorised: the reference with
    perfect guidance, the true depth limit and its violation, the actual thrust (the
    plant's thrust map over the block's states) and the commanded excess over the limit.
    The loop flushes every `LOG_BLOCK` steps and at the end, handing each finished row to its
    `on_row`, so a run that fails midway still streams every row it made.
    """

    def __init__(
        self, plant: PlantModel, vehicle: VehicleParams, mothership: MothershipParams
    ) -> None:
        self.plant, self.vehicle, self.mothership = plant, vehicle, mothership
        self.columns = vehicle_columns(vehicle)
        self._inputs = control_layout(vehicle).input_names
        self._thrusters = thruster_columns(vehicle)
        layout = plant.layout
        self._state = layout.index(ETA_NAMES + NU_NAMES)
        self._z = int(layout["z"])
        self._estimate = NAVIGATION.index(ETA_NAMES)
        self._ship = ETA.index(_MOTHERSHIP)
        self._pinv = thrust_allocation(vehicle)
        self._lower, self._upper = vehicle.thrusters.lower_N, vehicle.thrusters.upper_N
        widths = {
            "t": 1, "phase": 1, "stage": 1, "x": plant.n_states, "nav": NAVIGATION.size,
            "ms": ETA.size, "ms_est": ETA.size, "tau": len(self._inputs), "slack": 1,
            "solve_ms": 1, "qp_iterations": 1, "ok": 1, "rod": 3, "confidence": 1, "offset": 1,
            "hold": 1, "tracked": 4,
        }  # fmt: skip
        self._at: dict[str, slice] = {}
        start = 0
        for name, width in widths.items():
            self._at[name] = slice(start, start + width)
            start += width
        self._raw = np.zeros((LOG_BLOCK, start))
        self._n = 0
        self._finished = 0
        self._data: dict[str, np.ndarray] = {c: np.zeros(LOG_BLOCK) for c in self.columns}
        self._rows: list[dict] | None = None

    def __len__(self) -> int:
        """The finished rows."""
        return self._finished

    def append(
        self,
        t: float,
        stage: Stage,
        plant_state: np.ndarray,
        navigation: np.ndarray,
        mothership_true: np.ndarray,
        mothership_estimate: np.ndarray | None,
        command: Command,
        rod_tip_true: np.ndarray,
        optical_confidence: float,
        vertical_offset_m: float,
        hold_depth_m: float | None,
        tracked: np.ndarray | None = None,
    ) -> None:
        """One step's raw values (SI, rad; poses eta = [x, y, z, phi, theta, psi]).

        plant_state: the plant's state (its layout); navigation: the `NAVIGATION` estimate;
        mothership_estimate: the first predicted pose, None without guidance; rod_tip_true:
        [forward, starboard, down] from the fork mouth [m]; vertical_offset_m and
        hold_depth_m: the mission's setpoint offset and held depth (the reference with
        perfect guidance is the true docking point with these); tracked: the controller's
        reference [x, y, z, psi] at its first step (None: not known)."""
        if self._n == len(self._raw):
            self._raw = np.concatenate([self._raw, np.zeros_like(self._raw)])
        r, at = self._raw[self._n], self._at  # one row of the raw block
        r[0] = t
        r[1] = _PHASES.index(command.phase)
        r[2] = _STAGES.index(stage)
        r[at["x"]] = plant_state
        r[at["nav"]] = navigation
        r[at["ms"]] = mothership_true
        r[at["ms_est"]] = np.nan if mothership_estimate is None else mothership_estimate
        r[at["tau"]] = command.tau_end
        slack = command.slack
        r[at["slack"]] = slack.max() if slack.size else 0.0
        r[at["solve_ms"]] = command.solve_ms
        r[at["qp_iterations"]] = command.qp_iterations
        r[at["ok"]] = command.ok
        r[at["rod"]] = rod_tip_true
        r[at["confidence"]] = optical_confidence
        r[at["offset"]] = vertical_offset_m
        r[at["hold"]] = np.nan if hold_depth_m is None else hold_depth_m
        r[at["tracked"]] = np.nan if tracked is None else tracked
        self._n += 1

    @property
    def pending(self) -> int:
        """Rows appended but not yet finished."""
        return self._n - self._finished

    def flush(
        self,
        on_row: Callable[[dict], None] | None = None,
        on_block: Callable[[dict[str, np.ndarray]], None] | None = None,
    ) -> None:
        """Finish the rows appended since the last flush (and hand them to `on_row`, and
        to `on_block` as columns: numbers, phase and stage as their indices in `Phase` and
        `Stage`)."""
        lo, hi = self._finished, self._n
        if hi == lo:
            return
        block = self._block(self._raw[lo:hi])
        if on_block is not None:
            on_block(block)
        for name, values in block.items():
            column = self._data[name]
            if len(column) < hi:
                grown = np.zeros(max(2 * len(column), hi))
                grown[:lo] = column[:lo]
                column = self._data[name] = grown
            column[lo:hi] = values
        self._finished = hi
        self._rows = None
        if on_row is not None:
            for row in self._dicts(lo, hi):
                on_row(row)

    def _block(self, raw: np.ndarray) -> dict[str, np.ndarray]:
        at = self._at
        x, ms, ms_est, rod = (raw[:, at[k]] for k in ("x", "ms", "ms_est", "rod"))
        ref = docking_reference(ms, self.mothership, self.vehicle, raw[:, at["offset"]][:, 0])
        hold = raw[:, at["hold"]][:, 0]
        ref[:, ETA["z"]] = np.where(np.isfinite(hold), hold, ref[:, ETA["z"]])
        limit = depth_limit(ms, self.mothership, self.vehicle)
        thrust = np.asarray(self.plant.thrust(x.T)).reshape(-1, len(raw)).T
        commanded = raw[:, at["tau"]] @ self._pinv.T
        excess = np.maximum(commanded - self._upper, self._lower - commanded)
        block: dict[str, np.ndarray] = {"t": raw[:, 0], "phase": raw[:, 1], "stage": raw[:, 2]}
        block.update(zip(ETA_NAMES + NU_NAMES, x[:, self._state].T, strict=True))
        est = raw[:, at["nav"]][:, self._estimate]
        block.update({f"est_{n}": v for n, v in zip(ETA_NAMES, est.T, strict=True)})
        for n, i in zip(_MOTHERSHIP, self._ship, strict=True):
            block[f"ms_{n}"], block[f"est_ms_{n}"] = ms[:, i], ms_est[:, i]
        block.update({f"ref_{n}": ref[:, ETA[n]] for n in ("x", "y", "z", "psi")})
        tracked = raw[:, at["tracked"]]
        block.update({f"trk_{n}": tracked[:, i] for i, n in enumerate(("x", "y", "z", "psi"))})
        block.update(zip(self._inputs, raw[:, at["tau"]].T, strict=True))
        block.update(zip(self._thrusters, thrust.T, strict=True))
        block["slack"] = raw[:, at["slack"]][:, 0]
        block["solve_ms"] = raw[:, at["solve_ms"]][:, 0]
        block["qp_iterations"] = raw[:, at["qp_iterations"]][:, 0]
        block["solver_ok"] = raw[:, at["ok"]][:, 0]
        block["constraint_violation"] = np.maximum(0.0, excess.max(axis=1))
        block["depth_violation_m"] = np.maximum(0.0, x[:, self._z] - limit)
        block["rel_x_m"], block["rel_y_m"] = rod[:, 0], rod[:, 1]
        block["rel_height_m"] = -rod[:, 2]
        block["optical_confidence"] = raw[:, at["confidence"]][:, 0]
        return block

    def timeseries(self) -> dict[str, np.ndarray]:
        """The finished columns (`columns`): numbers as float arrays, phase and stage as
        their names, solver_ok as bools."""
        n = self._finished
        out: dict[str, np.ndarray] = {}
        for name in self.columns:
            values = self._data[name][:n]
            if name in ("phase", "stage"):
                out[name] = np.array(self._names(name, values))
            elif name == "solver_ok":
                out[name] = values.astype(bool)
            else:
                out[name] = values.copy()
        return out

    def rows(self) -> list[dict]:
        """The finished rows as dicts (keys: `columns`; plain floats, str and bool)."""
        if self._rows is None:
            self._rows = self._dicts(0, self._finished)
        return self._rows

    @staticmethod
    def _names(name: str, codes: np.ndarray) -> list[str]:
        members = _PHASES if name == "phase" else _STAGES
        return [members[int(k)].value for k in codes]

    def _dicts(self, lo: int, hi: int) -> list[dict]:
        cells = []
        for name in self.columns:
            values = self._data[name][lo:hi]
            if name in ("phase", "stage"):
                cells.append(self._names(name, values))
            elif name == "solver_ok":
                cells.append([bool(v) for v in values])
            else:
                cells.append(values.tolist())
        return [dict(zip(self.columns, row, strict=True)) for row in zip(*cells, strict=True)]


@dataclass
class MissionResult:
    """Outcome of one run; its timeseries (see `columns`) is `log`, one row per control step."""

    controller: str
    seed: int
    log: TimeseriesLog | None = None
    success: bool = False
    failure_cause: FailureCause | None = None
    docking_time_s: float | None = None
    phase_switch_time_s: float | None = None
    events: list[dict] = field(default_factory=list)
    wall_time_s: float = 0.0
    solver_failures: int = 0
    estimator: dict = field(default_factory=dict)
    interrupted: bool = False
    error: str | None = None  # the one-line message of a mid-run exception, if any

    @property
    def rows(self) -> list[dict]:
        """The timeseries rows, one dict per control step."""
        return [] if self.log is None else self.log.rows()

    def column(self, name: str) -> np.ndarray:
        return self.timeseries()[name]

    def timeseries(self) -> dict[str, np.ndarray]:
        """The timeseries as columns; {} without a row."""
        return self.log.timeseries() if self.log is not None and len(self.log) else {}


def plain(value):
    """A JSON-safe copy of an event detail value (enums by value, tuples as lists)."""
    if hasattr(value, "value"):
        return value.value
    if isinstance(value, tuple):
        return [float(v) for v in value]
    if isinstance(value, np.floating):
        return float(value)
    return value
