"""The plant's truth: a scenario's ``plant:`` section, the vehicle the simulation flies when
it is not the one the controller models.

Left out, the plant is the scenario's `vehicle` (the controller's model) and nothing
changes. Given, it states the truth either as another vehicle file (``vehicle:``, relative
to the scenario; its thrusters must be as many as the nominal vehicle's, which the
controller allocates over; the docking hardware stays the nominal's) or as errors applied
to the nominal vehicle (or to that file), per parameter group:

- ``mass_scale``, ``inertia_scale`` (one or [I_x, I_y, I_z]): multipliers of the mass and
  of the moments of inertia about the CG (a product of inertia I_jk by sqrt(k_j k_k)). The
  net buoyancy B - W stays as stated (a vehicle is ballasted to it; it is its own group).
- ``added_mass_scale``, ``linear_damping_scale``, ``quadratic_damping_scale`` (one or per
  DOF, surge .. yaw): multipliers >= 0 of M_A, D_L and the quadratic derivatives; a full
  matrix becomes S M S with S = diag(sqrt(k)), so entry (i, i) is k_i times the nominal
  one and the matrix stays symmetric and (semi-)definite.
- ``cg_offset_m``, ``cb_offset_m`` [m]: where the true CG and CB lie from the nominal ones
  (body frame). A vehicle stating the metacentric shorthand (CB above the CG by GM) has its
  CB at r_g - GM e_z; a horizontal offset needs GM_T = GM_L (one CB), a vertical one moves
  each GM.
- ``net_buoyancy_pct``: an offset of the net buoyancy by this percentage of the weight.
- ``thrusters``: ``efficiency`` (both directions) or ``forward_efficiency`` /
  ``reverse_efficiency``, ``lag_time_scale`` (the rpm lag k times slower: s -> k s, its DC
  gain kept) and ``dead_band_N`` (a command within it turns no propeller), shared or per
  unit under ``units: {NAME: ...}``. The vehicle's software turns a thrust command into rpm
  with the nominal map, and reads its rpm feedback with it; the water answers that rpm
  with the true map K' = efficiency x K, so the steady thrust delivered is efficiency x
  the command (`model.plant.build_plant`'s `software`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from uuv_casadi.config import FieldError, require, require_range
from uuv_casadi.errors import ConfigError, UserError
from uuv_casadi.model.derived import plant_step_problem
from uuv_casadi.model.dynamics import mass_matrix
from uuv_casadi.model.layout import DOF_NAMES
from uuv_casadi.model.params import (
    AddedMass,
    LinearDamping,
    QuadraticDamping,
    RpmLag,
    Vec3,
    Vec6,
    VehicleParams,
)
from uuv_casadi.model.plant import (
    ParametricStructureError,
    PlantModel,
    build_plant,
    parametric_plant,
    truth_parameters,
    with_truth,
)
from uuv_casadi.model.vehicle import load_vehicle

#: Largest multiplier a ``*_scale`` may state: beyond it the "error" is another vehicle.
MAX_SCALE = 10.0
#: Range of a thrust efficiency (delivered / nominal thrust at the same rpm).
EFFICIENCY = (1e-3, 2.0)
#: Range of ``lag_time_scale``.
LAG_TIME_SCALE = (0.05, 20.0)


def _scales(value: float | tuple[float, ...], n: int, key: str, low: float) -> np.ndarray:
    """`value` as n multipliers, each in [low, MAX_SCALE] (`FieldError` naming the entry)."""
    values = (value,) * n if isinstance(value, float) else value
    for i, k in enumerate(values):
        where = key if isinstance(value, float) else f"{key}[{i}]"
        why = "indefinite mass matrix" if key == "added_mass_scale" else "not physical"
        require(k >= low, where, f"expected a multiplier >= {low:g} (below: {why}), got {k:g}")
        require(k <= MAX_SCALE, where, f"expected a multiplier <= {MAX_SCALE:g}, got {k:g}")
    return np.array(values, dtype=float)


@dataclass(frozen=True)
class ThrusterError:
    """One thruster's (or every thruster's) truth against its nominal values."""

    efficiency: float | None = None
    forward_efficiency: float | None = None
    reverse_efficiency: float | None = None
    lag_time_scale: float | None = None
    dead_band_N: float | None = None

    def __post_init__(self) -> None:
        require(
            self.efficiency is None
            or (self.forward_efficiency is None and self.reverse_efficiency is None),
            "efficiency",
            "expected either efficiency or forward_efficiency/reverse_efficiency, not both",
        )
        for key in ("efficiency", "forward_efficiency", "reverse_efficiency"):
            value = getattr(self, key)
            if value is not None:
                require(value > 0, key, f"expected an efficiency > 0, got {value:g}")
                require_range(value, key, *EFFICIENCY)
        if self.lag_time_scale is not None:
            require_range(self.lag_time_scale, "lag_time_scale", *LAG_TIME_SCALE)
        if self.dead_band_N is not None:
            require(self.dead_band_N >= 0, "dead_band_N", "expected a dead band >= 0 N")

    def efficiencies(self) -> tuple[float | None, float | None]:
        """(forward, reverse) efficiency, None where not stated."""
        if self.efficiency is not None:
            return self.efficiency, self.efficiency
        return self.forward_efficiency, self.reverse_efficiency


@dataclass(frozen=True)
class ThrustersError(ThrusterError):
    """The shared thruster errors and each unit's own (by the vehicle file's names); a
    unit's stated key overrides the shared one."""

    units: dict[str, ThrusterError] = field(default_factory=dict)


@dataclass(frozen=True)
class PlantConfig:
    """The ``plant:`` section (module docstring); every key optional."""

    vehicle: str | None = None
    mass_scale: float | None = None
    inertia_scale: float | Vec3 | None = None
    added_mass_scale: float | Vec6 | None = None
    linear_damping_scale: float | Vec6 | None = None
    quadratic_damping_scale: float | Vec6 | None = None
    cg_offset_m: Vec3 | None = None
    cb_offset_m: Vec3 | None = None
    net_buoyancy_pct: float | None = None
    thrusters: ThrustersError | None = None

    def __post_init__(self) -> None:
        if self.mass_scale is not None:
            require(self.mass_scale > 0, "mass_scale", "expected a multiplier > 0")
            _scales(self.mass_scale, 1, "mass_scale", 1e-3)
        if self.inertia_scale is not None:
            _scales(self.inertia_scale, 3, "inertia_scale", 1e-3)
        for key in ("added_mass_scale", "linear_damping_scale", "quadratic_damping_scale"):
            if getattr(self, key) is not None:
                _scales(getattr(self, key), 6, key, 0.0)
        if self.net_buoyancy_pct is not None:
            require_range(self.net_buoyancy_pct, "net_buoyancy_pct", -100.0, 100.0, " %")


@dataclass(frozen=True)
class PlantTruth:
    """What the simulation flies: the true vehicle and each unit's dead band [N] (None:
    none); `source` the plant's vehicle file, if it names one."""

    vehicle: VehicleParams
    dead_band_N: tuple[float, ...] | None = None
    source: Path | None = None


def resolve_plant(
    config: PlantConfig | None, nominal: VehicleParams, source: str, base: Path
) -> PlantTruth | None:
    """The flown plant of a scenario `source` (its folder `base`) whose ``plant:`` section
    is `config`; None (the plant is the model) without one. Raises a `ConfigError` naming
    `source` and the ``plant.*`` key for a truth that cannot be flown."""
    if config is None:
        return None
    truth, path = nominal, None
    if config.vehicle is not None:
        try:
            path = (base / config.vehicle).resolve()
        except (OSError, RuntimeError, ValueError) as exc:
            raise ConfigError(source, "plant.vehicle", f"cannot resolve the path ({exc})") from None
        try:
            truth = load_vehicle(path)
        except UserError as exc:
            raise ConfigError(source, "plant.vehicle", str(exc)) from None
        n, m = len(nominal.thrusters.units), len(truth.thrusters.units)
        if m != n:
            raise ConfigError(
                source, "plant.vehicle",
                f"expected {n} thrusters (the vehicle's, which the controller allocates over), "
                f"got {m} in {path.name}",
            )  # fmt: skip
        truth = dataclasses.replace(truth, docking=nominal.docking)
    for key, apply in _GROUPS:
        value = getattr(config, key)
        if value is None:
            continue
        try:
            truth = apply(truth, value)
        except FieldError as exc:
            raise ConfigError(source, f"plant.{exc.field}", str(exc)) from None
    dead_band = None
    if config.thrusters is not None:
        truth, dead_band = _thrusters(truth, nominal, config.thrusters, source)
    eig = float(np.linalg.eigvalsh(mass_matrix(truth)).min())
    if eig <= 0:
        raise ConfigError(
            source,
            "plant",
            f"the flown mass matrix is not positive definite (min eigenvalue {eig:g})",
        )
    return PlantTruth(truth, dead_band, path)


def check_plant_step(truth: PlantTruth | None, source: str, step_s: float, speed: float) -> None:
    """Refuse a flown plant `simulation.plant_step_s` cannot integrate (`plant_step_problem`)."""
    if truth is None:
        return
    stiff = plant_step_problem(truth.vehicle, step_s, speed)
    if stiff:
        raise ConfigError(source, "simulation.plant_step_s", f"{stiff} (the flown plant)")


def _mass(v: VehicleParams, k: float) -> VehicleParams:
    rb = v.rigid_body
    key = "mass_scale"
    return _replace(v, key, rigid_body=_replace(rb, key, mass_kg=rb.mass_kg * k))


def _inertia(v: VehicleParams, value: float | Vec3) -> VehicleParams:
    """Moments x k_i, products I_jk x sqrt(k_j k_k): S I S with S = diag(sqrt(k))."""
    key = "inertia_scale"
    rb = v.rigid_body
    k = _scales(value, 3, key, 1e-3)
    pairs = ((0, 1), (0, 2), (1, 2))
    body = _replace(
        rb, key,
        inertia_kg_m2=tuple(float(i * s) for i, s in zip(rb.inertia_kg_m2, k, strict=True)),
        inertia_products_kg_m2=tuple(
            float(p * np.sqrt(k[a] * k[b]))
            for p, (a, b) in zip(rb.inertia_products_kg_m2, pairs, strict=True)
        ),
    )  # fmt: skip
    return _replace(v, key, rigid_body=body)


def _replace(obj: Any, key: str, **changes: Any) -> Any:
    """`dataclasses.replace`, its validation's `FieldError` named under `key`."""
    try:
        return dataclasses.replace(obj, **changes)
    except FieldError as exc:
        raise FieldError(key, f"gives an invalid vehicle: {exc.field}: {exc}") from None


def _matrix_scale(name: str, diagonal: type) -> Callable[[VehicleParams, Any], VehicleParams]:
    key = f"{name}_scale"

    def apply(v: VehicleParams, value: Any) -> VehicleParams:
        k = _scales(value, 6, key, 0.0)
        stated = getattr(v, name)
        if stated is not None:
            scaled = diagonal(*(float(d * s) for d, s in zip(stated.vector(), k, strict=True)))
            return _replace(v, key, **{name: scaled})
        root = np.sqrt(k)
        matrix = np.array(getattr(v, f"{name}_matrix"), dtype=float) * np.outer(root, root)
        return _replace(v, key, **{f"{name}_matrix": tuple(tuple(map(float, r)) for r in matrix)})

    return apply


def _quadratic(v: VehicleParams, value: Any) -> VehicleParams:
    k = _scales(value, 6, "quadratic_damping_scale", 0.0)
    vector = v.quadratic_damping.vector() * k
    return _replace(
        v, "quadratic_damping_scale", quadratic_damping=QuadraticDamping(*map(float, vector))
    )


def _offset(which: str) -> Callable[[VehicleParams, Any], VehicleParams]:
    key = f"{which}_offset_m"

    def apply(v: VehicleParams, value: Vec3) -> VehicleParams:
        rb, hs = v.rigid_body, v.hydrostatics
        d = np.array(value, dtype=float)
        if hs.cb_m is None:
            gm_t, gm_l = hs.gm_transverse_m, hs.gm_longitudinal_m
            if gm_t == gm_l:  # one CB: state it
                cb = np.array(rb.cg_m, dtype=float) - np.array([0.0, 0.0, gm_t])
                hs = _replace(hs, key, cb_m=tuple(map(float, cb)), gm_longitudinal_m=None,
                              gm_transverse_m=None)  # fmt: skip
            else:
                require(
                    d[0] == 0 and d[1] == 0, key,
                    "expected a vertical offset only: the vehicle's CB is the metacentric "
                    f"shorthand with GM_T {gm_t:g} m != GM_L {gm_l:g} m (state cb_m for more)",
                )  # fmt: skip
                sign = 1.0 if which == "cg" else -1.0
                hs = _replace(hs, key, gm_transverse_m=gm_t + sign * d[2],
                              gm_longitudinal_m=gm_l + sign * d[2])  # fmt: skip
        if which == "cb" and hs.cb_m is not None:
            hs = _replace(hs, key, cb_m=tuple(map(float, np.array(hs.cb_m) + d)))
        if which == "cg":
            rb = _replace(rb, key, cg_m=tuple(map(float, np.array(rb.cg_m) + d)))
        return _replace(v, key, rigid_body=rb, hydrostatics=hs)

    return apply


def offset_cb(v: VehicleParams, offset: Vec3) -> VehicleParams:
    """`v` with its CB moved by `offset` [m, body frame] (as ``cb_offset_m`` moves it)."""
    return _offset("cb")(v, offset)


def _buoyancy(v: VehicleParams, pct: float) -> VehicleParams:
    hs = v.hydrostatics
    net = hs.net_buoyancy_N + pct / 100.0 * v.weight_N
    key = "net_buoyancy_pct"
    return _replace(v, key, hydrostatics=_replace(hs, key, net_buoyancy_N=float(net)))


_GROUPS: tuple[tuple[str, Callable[[VehicleParams, Any], VehicleParams]], ...] = (
    ("mass_scale", _mass),
    ("inertia_scale", _inertia),
    ("added_mass_scale", _matrix_scale("added_mass", AddedMass)),
    ("linear_damping_scale", _matrix_scale("linear_damping", LinearDamping)),
    ("quadratic_damping_scale", _quadratic),
    ("cg_offset_m", _offset("cg")),
    ("cb_offset_m", _offset("cb")),
    ("net_buoyancy_pct", _buoyancy),
)


def _slower(lag: RpmLag, k: float) -> RpmLag:
    """G(k s): the same lag k times slower, its DC gain kept."""
    tau = getattr(lag, "time_constant_s", None)
    if tau is not None:  # first order: gain / (tau s + 1)
        return dataclasses.replace(lag, time_constant_s=tau * k)
    return dataclasses.replace(lag, gain=lag.gain / k**2, a1=lag.a1 / k, a0=lag.a0 / k**2)


def _thrusters(
    truth: VehicleParams, nominal: VehicleParams, config: ThrustersError, source: str
) -> tuple[VehicleParams, tuple[float, ...] | None]:
    """The flown thrusters (efficiency and lag per unit) and the dead bands [N]."""
    thr = truth.thrusters
    names = [u.name for u in nominal.thrusters.units]
    for name in config.units:
        if name not in names:
            raise ConfigError(
                source, f"plant.thrusters.units.{name}",
                f"no such thruster (the vehicle's are {', '.join(names)})",
            )  # fmt: skip
    upper, lower, lags = thr.upper_N, -thr.lower_N, thr.lags
    units, bands = [], []
    for i, (unit, name) in enumerate(zip(thr.units, names, strict=True)):
        own = config.units.get(name, ThrusterError())
        fwd, rev = own.efficiencies()
        shared_fwd, shared_rev = config.efficiencies()
        fwd = shared_fwd if fwd is None else fwd
        rev = shared_rev if rev is None else rev
        scale = own.lag_time_scale or config.lag_time_scale
        band = own.dead_band_N if own.dead_band_N is not None else config.dead_band_N
        bands.append(band or 0.0)
        if fwd is None and rev is None and scale is None:
            units.append(unit)
            continue
        key = f"plant.thrusters.units.{name}" if name in config.units else "plant.thrusters"
        try:
            units.append(
                dataclasses.replace(
                    unit,
                    forward_max_N=float(upper[i] * (1.0 if fwd is None else fwd)),
                    reverse_max_N=float(lower[i] * (1.0 if rev is None else rev)),
                    rated_rpm=float(thr.rated_rpms[i]),
                    lag=lags[i] if scale is None else _slower(lags[i], scale),
                )
            )
        except FieldError as exc:
            raise ConfigError(
                source, key, f"gives an invalid thruster: {exc.field}: {exc}"
            ) from None
    flown = dataclasses.replace(truth, thrusters=dataclasses.replace(thr, units=tuple(units)))
    return flown, (tuple(bands) if any(bands) else None)


class Flown(Protocol):
    """What these functions read of a loaded `Scenario`: its vehicle and plant truth."""

    @property
    def vehicle(self) -> VehicleParams: ...

    @property
    def plant(self) -> PlantTruth | None: ...


def flown_vehicle(scenario: Flown) -> VehicleParams:
    """The vehicle the simulation flies: the plant's truth, or the scenario's vehicle."""
    truth = scenario.plant
    return scenario.vehicle if truth is None else truth.vehicle


def flown_plant(scenario: Flown, faults: bool = False) -> tuple[PlantModel, str]:
    """The scenario's plant (with the fault input if `faults`) and the name its compiled
    grids are cached under: the model's (`build_plant(scenario.vehicle)`) when the
    scenario has no ``plant:`` section; a truth that differs from the model by numbers
    only flies the model's parametric plant (`model.plant.parametric_plant`) with its
    numbers bound, cached under the model's name: one compiled plant for every truth."""
    truth, nominal = scenario.plant, scenario.vehicle
    tag = ("faults",) if faults else ()
    if truth is None:
        if faults:
            return build_plant(nominal, faults=True), repr(("faults", nominal))
        return build_plant(nominal), repr(nominal)
    if truth.vehicle == nominal and truth.dead_band_N is None:  # plant: {} flies the model
        plant = build_plant(truth.vehicle, nominal, None, faults=faults)
        return plant, repr((*tag, "plant", nominal, truth.vehicle, None))
    try:
        theta = truth_parameters(nominal, truth.vehicle, truth.dead_band_N)
    except ParametricStructureError:  # another structure: its own plant
        plant = build_plant(truth.vehicle, nominal, truth.dead_band_N, faults=faults)
        return plant, repr((*tag, "plant", nominal, truth.vehicle, truth.dead_band_N))
    plant = with_truth(parametric_plant(nominal, faults), theta)
    return plant, repr((*tag, "parametric", nominal))


def plant_differences(scenario: Flown) -> dict[str, tuple[Any, Any]]:
    """Every flown value that differs from the model's, by name: (nominal, flown); empty
    for a plant that is the model."""
    truth = scenario.plant
    if truth is None:
        return {}
    nominal, flown = (
        _quantities(scenario.vehicle, None),
        _quantities(truth.vehicle, truth.dead_band_N),
    )
    return {k: (nominal.get(k), v) for k, v in flown.items() if nominal.get(k) != v}


def _quantities(v: VehicleParams, dead_band: tuple[float, ...] | None) -> dict[str, Any]:
    """The physical values the plant flies, by a name saying their unit."""
    rb = v.rigid_body
    out: dict[str, Any] = {"mass [kg]": rb.mass_kg}
    for axis, value in zip("xyz", rb.inertia_kg_m2, strict=True):
        out[f"I_{axis} [kg m^2]"] = value
    for pair, value in zip(("xy", "xz", "yz"), rb.inertia_products_kg_m2, strict=True):
        out[f"I_{pair} [kg m^2]"] = value
    for axis, value in zip("xyz", rb.cg_m, strict=True):
        out[f"CG {axis} [m]"] = value
    out["net buoyancy B - W [N]"] = v.hydrostatics.net_buoyancy_N
    arms = v.restoring_arms()
    for name, value in zip(("a_x", "a_y", "h_T", "h_L"), arms, strict=True):
        out[f"restoring {name} = (W r_g - B r_b) [N m]"] = float(value)
    for label, matrix in (
        ("M_A", v.added_mass_matrix_array),
        ("D_L", v.linear_damping_matrix_array),
    ):
        for i in range(6):
            for j in range(6):
                if i == j or matrix[i, j] != 0:
                    out[f"{label}[{DOF_NAMES[i]},{DOF_NAMES[j]}]"] = float(matrix[i, j])
    for name, value in zip(DOF_NAMES, v.quadratic_damping.vector(), strict=True):
        out[f"quadratic damping {name}"] = float(value)
    thr = v.thrusters
    for i, unit in enumerate(thr.units):
        out[f"{unit.name} thrust at rated rpm forward [N]"] = float(thr.upper_N[i])
        out[f"{unit.name} thrust at rated rpm reverse [N]"] = float(-thr.lower_N[i])
        lag = thr.lags[i]
        tau = getattr(lag, "time_constant_s", None)
        if tau is None:
            out[f"{unit.name} lag (gain, a1, a0)"] = (lag.gain, lag.a1, lag.a0)
        else:
            out[f"{unit.name} lag (gain, time constant [s])"] = (lag.gain, tau)
        out[f"{unit.name} dead band [N]"] = 0.0 if dead_band is None else dead_band[i]
    return out


def plant_lines(scenario: Flown) -> list[str]:
    """`check`'s lines: each flown value beside the model's (one line, 'nominal' if none)."""
    differences = plant_differences(scenario)
    truth = scenario.plant
    if truth is None:
        return ["# plant: the model (no plant: section)"]
    head = "# plant: flown values that differ from the controller's model (nominal -> flown)"
    if truth.source is not None:
        head += f"; from {truth.source}"
    if not differences:
        return [head, "#   none: the flown plant equals the model"]
    width = max(len(k) for k in differences)
    return [head] + [
        f"#   {k:<{width}}  {_show(a)} -> {_show(b)}" for k, (a, b) in differences.items()
    ]


def plant_record(scenario: Flown) -> str | dict[str, dict[str, Any]]:
    """What metrics.json records of the plant flown: "nominal", or each differing value as
    {"nominal": ..., "flown": ...}."""
    differences = plant_differences(scenario)
    if scenario.plant is None:
        return "nominal"
    return {k: {"nominal": _plain(a), "flown": _plain(b)} for k, (a, b) in differences.items()}


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _show(value: Any) -> str:
    if isinstance(value, tuple):
        return "(" + ", ".join(f"{x + 0.0:.6g}" for x in value) + ")"
    return "-" if value is None else f"{value + 0.0:.6g}"
