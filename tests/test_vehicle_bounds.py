"""Vehicle and mother-ship files: implausible lengths, positions and coefficients refused at
load time under their own key (issue 37), `model show` on every valid vehicle form, and a
plant step too coarse for the vehicle's fastest mode refused by `check` (RK4 would
diverge: shown on the plant itself)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import yaml

from uuv_casadi.cli import main
from uuv_casadi.errors import MAX_MESSAGE_CHARS, ConfigError
from uuv_casadi.model.derived import RK4_RADIUS, fastest_mode, plant_step_problem, summary
from uuv_casadi.model.mothership import load_mothership
from uuv_casadi.model.plant import build_plant
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.plant_integrator import PlantIntegrator

from .conftest import MOTHERSHIP_FILE, ROOT, VEHICLE_FILE

PAPER = ROOT / "configs" / "paper_docking.yaml"
HEAVY = ROOT / "models" / "bluerov2_heavy.yaml"
SIX = ROOT / "models" / "bluerov2.yaml"
SHIPPED = [VEHICLE_FILE, HEAVY, SIX]
FIVE = ["surge", "sway", "heave", "pitch", "yaw"]


def _write(tmp_path, data, name="variant.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _variant(tmp_path, edit, source=VEHICLE_FILE):
    data = yaml.safe_load(source.read_text())
    edit(data)
    return _write(tmp_path, data)


def _set(path: str, value):
    def edit(data):
        *parents, leaf = path.split(".")
        node = data
        for key in parents:
            node = node[int(key)] if key.isdigit() else node[key]
        node[int(leaf) if leaf.isdigit() else leaf] = value

    return edit


def _full_matrices(which=("added_mass", "linear_damping")):
    """The diagonal derivatives rewritten as the full 6x6 M_A and/or D_L (positive)."""

    def edit(data):
        for key in which:
            values = [-v for v in data.pop(key).values()]
            data[f"{key}_matrix"] = np.diag(values).tolist()

    return edit


def _metacentric_as_cb(data):
    hs = data["hydrostatics"]
    hs["cb_m"] = [0.0, 0.0, -hs.pop("gm_longitudinal_m")]
    hs.pop("gm_transverse_m")


def _per_unit_limits_and_lag(data):
    thr = data["thrusters"]
    limit = thr.pop("max_thrust_N")
    for unit in thr["units"]:
        unit.update(forward_max_N=limit, reverse_max_N=0.8 * limit, rated_rpm=1400.0)
    thr["units"][0]["lag"] = {"gain": 0.6, "a1": 1.2, "a0": 0.6}


def _undamped_surge(data):
    data["linear_damping"]["X_u"] = 0.0
    data["quadratic_damping"]["X_uu"] = 0.0


def _coupled(data):
    _full_matrices()(data)
    data["added_mass_matrix"][1][5] = data["added_mass_matrix"][5][1] = 150.0
    data["linear_damping_matrix"][1][5] = 80.0
    data["controlled_dofs"] = FIVE
    data["predicted_dofs"] = ["roll"]


# ---------------------------------------------------------------- model show


VARIANTS = {
    "full_damping_matrix": _full_matrices(("linear_damping",)),  # the escape: AttributeError
    "full_added_mass_matrix": _full_matrices(("added_mass",)),
    "both_full_matrices": _full_matrices(),
    "coupled_with_dofs_stated": _coupled,
    "cb_instead_of_metacentric_heights": _metacentric_as_cb,
    "per_unit_limits_and_lag": _per_unit_limits_and_lag,
    "undamped_surge": _undamped_surge,
}


def _strict_json(text: str):
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("name", list(VARIANTS))
def test_model_show_works_on_every_vehicle_form(tmp_path, capsys, name):
    """`model show` (text and strict JSON) exits 0 on each optional form; the full-matrix
    forms give the diagonal form's figures."""
    path = _variant(tmp_path, VARIANTS[name])
    assert main(["model", "show", str(path)]) == 0, capsys.readouterr().err
    assert "vehicle han2025_uuv" in capsys.readouterr().out
    assert main(["model", "show", str(path), "--json"]) == 0
    info = _strict_json(capsys.readouterr().out)
    reference = summary(load_vehicle(VEHICLE_FILE))
    if name in ("full_damping_matrix", "full_added_mass_matrix", "both_full_matrices"):
        assert info == _strict_json(json.dumps(reference, allow_nan=False))
    if name == "undamped_surge":  # nothing damps surge: no top speed, not "Infinity"
        assert info["max_speed"]["u"] is None
        assert main(["model", "show", str(path)]) == 0
        assert "u unbounded" in capsys.readouterr().out


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_model_show_on_every_shipped_vehicle(capsys, path):
    assert main(["model", "show", str(path), "--json"]) == 0
    info = _strict_json(capsys.readouterr().out)
    assert all(v is None or np.isfinite(v) for v in info["max_speed"].values())


# ---------------------------------------------------------------- bounds


BAD = [
    # The escapes: each passed `check` and every flight ended `diverged`.
    (_set("linear_damping.X_u", -1e12), r"linear_damping\.X_u: expected \|entry\| <= 1000 1/s"),
    (
        lambda d: (_metacentric_as_cb(d), _set("hydrostatics.cb_m", [0.0, 0.0, -1e6])(d)),
        r"hydrostatics\.cb_m: expected each coordinate within the vehicle's size \(5 m\)",
    ),
    # The rest of the bounds, one per key.
    (_set("rigid_body.length_m", 5e3), r"rigid_body\.length_m: expected 0\.001 <= length_m"),
    (_set("rigid_body.diameter_m", 1e-4), r"rigid_body\.diameter_m: expected 0\.001"),
    (_set("rigid_body.cg_m", [0.0, 6.0, 0.0]), r"rigid_body\.cg_m: expected each coordinate"),
    (_set("rigid_body.inertia_kg_m2", [460, 400, 1800]), r"inertia_kg_m2: expected a rigid body"),
    (_set("hydrostatics.gm_transverse_m", 40.0), r"hydrostatics\.gm_transverse_m: expected a"),
    (_set("hydrostatics.net_buoyancy_N", -2e4), r"net_buoyancy_N: expected a buoyancy W \+"),
    (_set("hydrostatics.water_density_kg_m3", 10.0), r"water_density_kg_m3: expected 900"),
    (_set("added_mass.M_qdot", -2e6), r"added_mass\.M_qdot: expected \|entry\| <= 1000 x"),
    (
        lambda d: (_full_matrices()(d), _set("added_mass_matrix.0.4", 3e7)(d)),
        r"added_mass_matrix\[0\]\[4\]: expected \|entry\|",
    ),
    (
        lambda d: (_full_matrices()(d), _set("linear_damping_matrix.2.3", -1e9)(d)),
        r"linear_damping_matrix\[2\]\[3\]: expected \|entry\|",
    ),
    (_set("quadratic_damping.Z_ww", 200.0), r"quadratic_damping\.Z_ww: expected <= 0"),
    (_set("quadratic_damping.N_rr", -2e6), r"quadratic_damping\.N_rr: expected \|N_rr\| <= 1000"),
    (_set("thrusters.units.2.position_m", [0.0, 0.0, 9.0]), r"units\[2\]\.position_m: expected"),
    (_set("docking.rod_tip_m", [0.0, 0.0, 80.0]), r"docking\.rod_tip_m: expected each coord"),
    (_set("docking.camera_m", [-7.0, 0.0, 0.3]), r"docking\.camera_m: expected each coord"),
    (_set("thrusters.lag.gain", 50.0), r"thrusters\.lag\.gain: expected a DC gain"),
]


@pytest.mark.parametrize(("edit", "message"), BAD)
def test_an_implausible_vehicle_value_is_refused_under_its_key(tmp_path, edit, message):
    path = _variant(tmp_path, edit)
    with pytest.raises(ConfigError, match=message) as info:
        load_vehicle(path)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and "\n" not in text and len(text) <= MAX_MESSAGE_CHARS


def test_a_thrust_limit_beyond_a_thousand_times_the_weight(tmp_path):
    """A 13.5 kg BlueROV2 Heavy with a 2e5 N thruster (its weight is 133 N)."""
    path = _variant(tmp_path, _set("thrusters.units.4.forward_max_N", 2e5), HEAVY)
    with pytest.raises(ConfigError, match=r"units\[4\]\.forward_max_N: expected at most 1000 x"):
        load_vehicle(path)


def test_values_just_inside_the_bounds_load(tmp_path):
    """The bounds are bounds, not a taste: damping at 999 x the mass, a CB at the hull's
    end, added mass at 900 x the inertia, a rod as long as the vehicle all load."""

    def edit(data):
        data["linear_damping"]["X_u"] = -999.0 * 1440
        _metacentric_as_cb(data)
        data["hydrostatics"]["cb_m"] = [0.0, 0.0, -5.0]
        data["added_mass"]["K_pdot"] = -900.0 * 460
        data["docking"]["rod_tip_m"] = [0.0, 0.0, 5.0]

    load_vehicle(_variant(tmp_path, edit))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (_set("predicted_dofs", ["bogus"]), r"predicted_dofs\[0\]: unknown DOF 'bogus'"),
        (
            lambda d: d.update(controlled_dofs=FIVE, predicted_dofs=["roll", "bogus"]),
            r"predicted_dofs\[1\]: unknown DOF 'bogus'",
        ),
        (_set("predicted_dofs", ["roll", "roll"]), r"predicted_dofs\[1\]: roll is listed twice"),
        (_set("controlled_dofs", ["surge", "swy"]), r"controlled_dofs\[1\]: unknown DOF 'swy'"),
        (_set("controlled_dofs", ["yaw", "yaw"]), r"controlled_dofs\[1\]: yaw is listed twice"),
        (_set("controlled_dofs", []), r"controlled_dofs: expected at least one DOF"),
    ],
    ids=[
        "predicted",
        "predicted_with_controlled",
        "predicted_twice",
        "controlled",
        "controlled_twice",
        "controlled_empty",
    ],
)
def test_a_bad_dof_entry_is_reported_under_its_own_key(tmp_path, edit, message):
    """Before: a bad `predicted_dofs` entry was reported under `thrusters.units` (or
    `controlled_dofs` when that was stated), duplicates passed silently."""
    with pytest.raises(ConfigError, match=message):
        load_vehicle(_variant(tmp_path, edit))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (_set("length_m", 2e3), r"length_m: expected 0\.001 <= length_m <= 1000"),
        (_set("fork.position_m", [0.0, 0.0, -1e6]), r"fork\.position_m: expected each coordinate"),
        (_set("light_array_m", [30.0, 0.0, -1.1]), r"light_array_m: expected each coordinate"),
        (_set("usbl_transponder_m", [0, 0, 1e4]), r"usbl_transponder_m: expected each coordinate"),
        (_set("fork.entry_height_m", 50.0), r"fork\.entry_height_m: expected a height within"),
    ],
)
def test_an_implausible_mothership_value_is_refused_under_its_key(tmp_path, edit, message):
    with pytest.raises(ConfigError, match=message):
        load_mothership(_variant(tmp_path, edit, MOTHERSHIP_FILE))


def test_every_shipped_file_passes_the_bounds():
    for path in sorted((ROOT / "models").glob("*.yaml")):
        loader = load_mothership if "length_m" in yaml.safe_load(path.read_text()) else load_vehicle
        loader(path)


# ---------------------------------------------------------------- check and the plant step


def _scenario(tmp_path, vehicle_path):
    data = yaml.safe_load(PAPER.read_text())
    data["vehicle"], data["mothership"] = str(vehicle_path), str(MOTHERSHIP_FILE)
    return _write(tmp_path, data, "scenario.yaml")


@pytest.mark.parametrize(
    "edit",
    [
        _set("linear_damping.X_u", -1e12),
        lambda d: (_metacentric_as_cb(d), _set("hydrostatics.cb_m", [0.0, 0.0, -1e6])(d)),
    ],
    ids=["damping_1e12", "cb_1e6_below"],
)
def test_check_refuses_the_escaped_vehicles_in_one_line(tmp_path, capsys, edit):
    scenario = _scenario(tmp_path, _variant(tmp_path, edit))
    assert main(["check", str(scenario)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "variant.yaml: " in err[0] and "Traceback" not in err[0]


def _with_surge_damping(rate_s: float):
    """The paper's vehicle with its surge damping set so that D/M in surge is `rate_s`."""
    mass = 1440 + 217  # M in surge (rigid body + added mass) [kg]
    return _set("linear_damping.X_u", -rate_s * mass)


def _surge_after(vehicle, step_s: float) -> float:
    """|u| after 1 s of the plant from u = 0.1 m/s with no thrust, on RK4 steps of `step_s`."""
    integrator = PlantIntegrator(build_plant(vehicle), step_s)
    x0 = np.zeros(integrator.plant.n_states)
    x0[0], x0[8] = 0.1, 10.0
    zero = np.zeros(integrator.plant.n_thrusters)
    return abs(float(integrator.advance(x0, zero, zero, np.zeros(3), 1.0)[0]))


def test_a_plant_step_that_rk4_cannot_resolve_is_refused_and_would_diverge(tmp_path):
    """Damping within the bounds (500 1/s) but the paper's 0.02 s plant step: `check`
    refuses it naming simulation.plant_step_s; on the plant itself a step 1.2x the limit
    grows the velocity (divergence) and 0.9x the limit damps it."""
    vehicle = load_vehicle(_variant(tmp_path, _with_surge_damping(500.0)))
    rate, mode = fastest_mode(vehicle, 0.5)
    assert rate == pytest.approx(500.0, rel=0.02) and mode.startswith("damping")
    limit = RK4_RADIUS / rate
    assert plant_step_problem(vehicle, 0.9 * limit, 0.5) == ""
    assert plant_step_problem(vehicle, 0.02, 0.5).startswith(f"expected <= {limit:.3g} s")
    assert not _surge_after(vehicle, 1.2 * limit) < 1e3  # grows to 1e3, inf or nan
    assert _surge_after(vehicle, 0.9 * limit) < 1e-3
    with pytest.raises(ConfigError, match=r"simulation\.plant_step_s: expected <= 0\.00") as info:
        load_scenario(_scenario(tmp_path, tmp_path / "variant.yaml"))
    assert "variant.yaml" in str(info.value)


def test_a_thruster_lag_faster_than_the_plant_step_is_named():
    heavy = load_vehicle(HEAVY)
    rate, mode = fastest_mode(heavy, 0.5)
    assert rate == pytest.approx(30.0) and mode == "thruster T1's rpm lag"  # omega_n = 30
    assert plant_step_problem(heavy, 0.01, 0.5) == ""  # bluerov2_docking.yaml's step
    assert "rpm lag" in plant_step_problem(heavy, 0.1, 0.5)
    fast = dataclasses.replace(heavy.thrusters.lag, gain=9e3, a1=180.0, a0=9e3)
    units = (dataclasses.replace(heavy.thrusters.units[0], lag=fast), *heavy.thrusters.units[1:])
    quick = dataclasses.replace(heavy, thrusters=dataclasses.replace(heavy.thrusters, units=units))
    assert fastest_mode(quick, 0.5)[0] == pytest.approx(np.sqrt(9e3))
