"""The plant's truth (a scenario's ``plant:`` section): a flown plant that differs from the
controller's model by exactly what the section states, checked against hand-written
numbers of the paper vehicle (models/han2025_uuv.yaml); without the section the plant is
the model; bad input is one line naming file and key."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.errors import ConfigError
from uuv_casadi.fieldlog.reader import read_inputs
from uuv_casadi.fieldlog.recorder import mcap_available
from uuv_casadi.model.plant import build_plant
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.plant_truth import (
    PlantConfig,
    flown_plant,
    flown_vehicle,
    plant_differences,
    plant_record,
    resolve_plant,
)
from uuv_casadi.simulation.plant_integrator import PlantIntegrator

from .conftest import PAPER, ROOT, assert_refused_in_one_line

# The paper vehicle by hand (models/han2025_uuv.yaml): CG at the origin, diagonal M and D.
MASS, G, NET = 1440.0, 9.81, 200.0
M_DIAG = np.array([1440 + 217, 1440 + 1700, 1440 + 1700, 460 + 30, 1400 + 3500, 1800 + 3500])
D_LINEAR = np.array([400.0, 600, 800, 200, 2000, 2000])
D_QUAD = np.array([10.0, 80, 200, 50, 800, 800])
GM = 0.03
RPM_DC = 0.56 / 0.57  # the lag's DC gain: rpm out per rpm commanded
SHORT = (
    "simulation: {duration_s: 15, plant_execution: casadi}\ncontrollers: {qlpv_backend: casadi}\n"
)


def _scenario(tmp_path: Path, plant: str, name: str = "s.yaml"):
    path = tmp_path / name
    path.write_text(f"base: {PAPER}\nplant:\n{plant}")
    return path


def _rhs(plant, x, thrust):
    return np.array(plant.rhs(x, thrust, np.zeros(3))).ravel()


def _state(n_thrusters: int) -> np.ndarray:
    """A moving, level vehicle at 6 m depth, its propellers at rest."""
    x = np.zeros(12 + 2 * n_thrusters)
    x[:6] = [0.5, 0.2, 0.1, 0.05, 0.03, 0.04]
    x[8] = 6.0
    return x


def test_without_a_plant_section_the_plant_is_the_model():
    scenario = load_scenario(PAPER)
    assert scenario.plant is None
    assert flown_vehicle(scenario) is scenario.vehicle
    _, name = flown_plant(scenario)
    assert name == repr(scenario.vehicle)  # the compiled grids' cache name as before
    assert plant_differences(scenario) == {} and plant_record(scenario) == "nominal"


def test_an_empty_plant_section_flies_exactly_the_model(tmp_path):
    """plant: {} takes the software/truth route of `build_plant` and gives the model's
    numbers bit for bit (right-hand side, delivered thrust, rpm feedback)."""
    scenario = load_scenario(_scenario(tmp_path, "  {}\n"))
    assert scenario.plant is not None and scenario.plant.vehicle == scenario.vehicle
    assert plant_record(scenario) == {}
    flown, _ = flown_plant(scenario)
    model = build_plant(scenario.vehicle)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, t = rng.normal(size=flown.n_states), 300 * rng.normal(size=flown.n_thrusters)
        assert np.array_equal(_rhs(flown, x, t), _rhs(model, x, t))
        assert np.array_equal(np.array(flown.forces(x)), np.array(model.forces(x)))
        assert np.array_equal(np.array(flown.thrust(x)), np.array(model.thrust(x)))


def test_damping_errors_change_the_acceleration_by_the_stated_difference(tmp_path):
    """Linear and quadratic damping x1.3: the plant's nu_dot minus the model's is
    -M^-1 (0.3 (D_L + D_Q |nu|) nu), the model's one-step prediction error, by hand."""
    scenario = load_scenario(
        _scenario(tmp_path, "  linear_damping_scale: 1.3\n  quadratic_damping_scale: 1.3\n")
    )
    flown, _ = flown_plant(scenario)
    model = build_plant(scenario.vehicle)
    x = _state(6)
    nu = x[:6]
    error = _rhs(flown, x, np.zeros(6))[:6] - _rhs(model, x, np.zeros(6))[:6]
    expected = -0.3 * (D_LINEAR + D_QUAD * np.abs(nu)) * nu / M_DIAG
    assert np.all(np.abs(expected) > 1e-4)
    np.testing.assert_allclose(error, expected, rtol=1e-9, atol=1e-15)


def test_mass_and_added_mass_errors_change_the_mass_matrix(tmp_path):
    """Mass x1.1 and surge added mass x0.7: from rest, level, T1 and T2 (on the centre line)
    at 1000 rpm push T = 2 K n^2 and accelerate the plant by T / (1.1 m + 0.7 (-X_udot));
    the net buoyancy stays as stated (its own group)."""
    scenario = load_scenario(
        _scenario(
            tmp_path,
            "  mass_scale: 1.1\n  added_mass_scale: [0.7, 1, 1, 1, 1, 1]\n"
            "  inertia_scale: [1.1, 1, 1]\n",
        )
    )
    flown, _ = flown_plant(scenario)
    x = np.zeros(flown.n_states)
    x[8] = 6.0
    rpm = 1000.0
    x[12:14] = rpm  # T1, T2: surge, at the origin's height
    thrust = 2 * 600.0 / 1500.0**2 * rpm**2
    u_dot = _rhs(flown, x, np.zeros(6))[0]
    np.testing.assert_allclose(u_dot, thrust / (1.1 * MASS + 0.7 * 217), rtol=1e-12)
    assert flown_vehicle(scenario).hydrostatics.net_buoyancy_N == NET  # its own group
    assert flown_vehicle(scenario).rigid_body.inertia_kg_m2 == pytest.approx((506, 1400, 1800))


def test_thrust_efficiency_delivers_that_share_of_the_command(tmp_path):
    """Efficiency 0.8 (T3: 0.9 forward, 0.7 reverse): flown from rest for 40 s on a fixed
    command, the delivered thrust is efficiency x DC gain^2 x the command, while the rpm
    feedback the vehicle's software reads (nominal map) is the model's reading of that rpm."""
    scenario = load_scenario(
        _scenario(
            tmp_path,
            "  thrusters:\n    efficiency: 0.8\n    units:\n"
            "      T3: {forward_efficiency: 0.9, reverse_efficiency: 0.7}\n",
        )
    )
    flown, _ = flown_plant(scenario)
    model = build_plant(scenario.vehicle)
    command = np.array([300.0, -300.0, 200.0, -200.0, 100.0, -100.0])
    integrator = PlantIntegrator(flown, 0.02)
    x = _state(6)
    for _ in range(4):
        x = integrator.advance(x, command, command, np.zeros(3), 10.0)
    efficiency = np.array([0.8, 0.8, 0.9, 0.8, 0.8, 0.8])  # T3's command is forward
    delivered = np.array(flown.thrust(x)).ravel()
    expected = efficiency * RPM_DC**2 * command
    np.testing.assert_allclose(delivered, expected, rtol=1e-6)
    np.testing.assert_allclose(np.array(flown.forces(x)), np.array(model.forces(x)), rtol=1e-12)
    reverse = _scenario(
        tmp_path, "  thrusters: {units: {T3: {reverse_efficiency: 0.7}}}\n", "r.yaml"
    )
    flown_r, _ = flown_plant(load_scenario(reverse))
    x = _state(6)
    x = PlantIntegrator(flown_r, 0.02).advance(x, -command, -command, np.zeros(3), 40.0)
    np.testing.assert_allclose(
        np.array(flown_r.thrust(x)).ravel()[2], 0.7 * RPM_DC**2 * -command[2], rtol=1e-6
    )


def test_dead_band_and_slower_lag(tmp_path):
    """A command within T3's 50 N dead band turns no propeller; T4's lag twice as slow
    keeps its DC gain and halves its poles."""
    scenario = load_scenario(
        _scenario(
            tmp_path,
            "  thrusters:\n    units:\n"
            "      T3: {dead_band_N: 50}\n      T4: {lag_time_scale: 2}\n",
        )
    )
    flown, _ = flown_plant(scenario)
    x = _state(6)
    rpm_ddot = _rhs(flown, x, np.array([0, 0, 30.0, 30.0, 0, 0]))[18:]
    assert rpm_ddot[2] == 0 and rpm_ddot[3] > 0
    assert _rhs(flown, x, np.array([0, 0, 60.0, 0, 0, 0]))[18 + 2] > 0
    nominal, slower = scenario.vehicle.thrusters.lags[3], flown_vehicle(scenario).thrusters.lags[3]
    assert slower.dc_gain == pytest.approx(nominal.dc_gain, rel=1e-12)
    np.testing.assert_allclose(
        np.sort_complex(np.roots([1, slower.a1, slower.a0])),
        np.sort_complex(np.roots([1, nominal.a1, nominal.a0])) / 2,
        rtol=1e-12,
    )


def test_cg_cb_and_buoyancy_offsets_move_the_restoring_terms(tmp_path):
    """CG 1 cm forward and 2 cm down, CB fixed: the restoring arms are W dx and
    W dz + B GM (Fossen eq. 4.6 by hand); net buoyancy +2 % of the weight."""
    scenario = load_scenario(
        _scenario(tmp_path, "  cg_offset_m: [0.01, 0, 0.02]\n  net_buoyancy_pct: 2\n")
    )
    flown = flown_vehicle(scenario)
    weight = MASS * G
    net = NET + 0.02 * weight
    assert flown.hydrostatics.net_buoyancy_N == pytest.approx(net, rel=1e-12)
    a_x, a_y, h_t, h_l = flown.restoring_arms()
    buoyancy = weight + net
    np.testing.assert_allclose([a_x, a_y], [weight * 0.01, 0.0], atol=1e-9)
    np.testing.assert_allclose([h_t, h_l], [weight * 0.02 + buoyancy * GM] * 2, rtol=1e-12)
    differences = plant_differences(scenario)
    assert differences["CG z [m]"] == (0.0, 0.02)
    assert set(plant_record(scenario)) == set(differences)


def test_a_full_added_mass_matrix_is_scaled_per_dof_symmetrically():
    """S M_A S with S = diag(sqrt(k)): diagonal k_i x nominal, off-diagonal sqrt(k_i k_j)."""
    nominal = load_scenario(PAPER).vehicle
    m_a = np.diag([217.0, 1700, 1700, 30, 3500, 3500])
    m_a[1, 5] = m_a[5, 1] = 400.0
    full = dataclasses.replace(
        nominal, added_mass=None, added_mass_matrix=tuple(tuple(map(float, r)) for r in m_a)
    )
    k = (1.0, 0.5, 1.0, 1.0, 1.0, 2.0)
    truth = resolve_plant(PlantConfig(added_mass_scale=k), full, "s.yaml", Path("."))
    flown = truth.vehicle.added_mass_matrix_array
    np.testing.assert_allclose(np.diag(flown), np.diag(m_a) * k, rtol=1e-12)
    assert flown[1, 5] == flown[5, 1] == pytest.approx(400.0 * np.sqrt(0.5 * 2.0), rel=1e-12)


def test_another_vehicle_file_is_flown_with_the_models_docking_hardware(tmp_path):
    text = (ROOT / "models" / "han2025_uuv.yaml").read_text().replace("X_u: -400", "X_u: -500")
    (tmp_path / "truth.yaml").write_text(text)
    scenario = load_scenario(_scenario(tmp_path, "  vehicle: truth.yaml\n"))
    assert plant_differences(scenario) == {"D_L[surge,surge]": (400.0, 500.0)}
    assert scenario.plant.source == (tmp_path / "truth.yaml").resolve()
    assert flown_vehicle(scenario).docking == scenario.vehicle.docking


@pytest.mark.parametrize(
    ("plant", "key", "expected"),
    [
        ("  mass_scal: 1.1\n", "plant.mass_scal", "unknown key"),
        ("  thrusters: {efficiency: -0.2}\n", "plant.thrusters.efficiency", "efficiency > 0"),
        ("  added_mass_scale: [1, -0.5, 1, 1, 1, 1]\n", "plant.added_mass_scale[1]", "indefinite"),
        ("  thrusters: {units: {T9: {efficiency: 0.9}}}\n", "plant.thrusters.units.T9", "T1, T2"),
        ("  thrusters: {efficiency: 0.9, forward_efficiency: 0.8}\n", "plant.thrusters.efficiency",
         "not both"),
        ("  vehicle: ../nowhere.yaml\n", "plant.vehicle", "cannot read"),
        (f"  vehicle: {ROOT / 'models' / 'bluerov2_heavy.yaml'}\n", "plant.vehicle",
         "expected 6 thrusters"),
        ("  inertia_scale: [10, 0.1, 0.1]\n", "plant.inertia_scale", "rigid body"),
        ("  linear_damping_scale: 11\n", "plant.linear_damping_scale", "<= 10"),
    ],
)  # fmt: skip
def test_bad_plant_input_is_one_line_naming_file_and_key(tmp_path, plant, key, expected):
    assert_refused_in_one_line(_scenario(tmp_path, plant), key, expected)


def test_check_prints_nominal_beside_flown(tmp_path):
    path = _scenario(tmp_path, "  thrusters: {efficiency: 0.8}\n")
    out = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "check", str(path)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    lines = [line for line in out.splitlines() if "T1 thrust at rated rpm forward" in line]
    assert len(lines) == 1 and lines[0].rstrip().endswith("600 -> 480")
    plain = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "check", str(PAPER)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert "# plant:" not in plain


def test_a_perturbed_plant_flies_a_closed_loop_run(tmp_path):
    """PID for 15 s against a plant with every group perturbed: the run flies to its end,
    another trajectory than the model's plant gives, and metrics.json records what was
    flown (3 s on a laptop core)."""
    from uuv_casadi.reporting import run_to_dir

    path = _scenario(
        tmp_path,
        "  mass_scale: 1.05\n  added_mass_scale: 1.3\n  linear_damping_scale: 0.7\n"
        "  quadratic_damping_scale: 1.3\n  cg_offset_m: [0, 0, 0.01]\n  net_buoyancy_pct: 1\n"
        "  thrusters: {efficiency: 0.85, lag_time_scale: 1.2, dead_band_N: 2}\n" + SHORT,
    )
    scenario = load_scenario(path)
    result, metrics = run_to_dir(
        scenario, ControllerKind.PID, tmp_path / "out", progress=False, plots=False,
        record=mcap_available(),
    )  # fmt: skip
    assert result.failure_cause is not None and result.error is None
    nominal, _ = run_to_dir(
        load_scenario(_scenario(tmp_path, "  {}\n" + SHORT, "n.yaml")), ControllerKind.PID,
        tmp_path / "nominal", progress=False, plots=False, record=False,
    )  # fmt: skip
    flown_u, model_u = result.timeseries()["u"], nominal.timeseries()["u"]
    assert len(flown_u) == len(model_u) and np.abs(flown_u - model_u).max() > 1e-3
    assert metrics["simulated_s"] == pytest.approx(15.0, abs=0.2)
    written = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert written["plant"]["mass [kg]"] == {"nominal": 1440.0, "flown": 1512.0}
    assert written["plant"]["T1 thrust at rated rpm forward [N]"]["flown"] == pytest.approx(510.0)
    if mcap_available():  # run.mcap's metadata: the same record
        metadata = read_inputs(tmp_path / "out" / "run.mcap").metadata
        assert json.loads(metadata["plant"]) == written["plant"]


def test_cb_offsets_with_and_without_a_stated_cb():
    """A stated CB (BlueROV2 Heavy) moves by the offset: h = W z_g - B (z_b + dz). The
    shorthand with GM_T != GM_L moves each GM by a vertical offset and refuses a horizontal
    one, naming the key."""
    heavy = load_scenario(ROOT / "configs" / "bluerov2_docking.yaml").vehicle
    truth = resolve_plant(PlantConfig(cb_offset_m=(0, 0, 0.005)), heavy, "s.yaml", Path("."))
    w, b = heavy.weight_N, heavy.buoyancy_N
    z_g, z_b = heavy.rigid_body.cg_m[2], heavy.hydrostatics.cb_m[2]
    assert truth.vehicle.restoring_arms()[2] == pytest.approx(w * z_g - b * (z_b + 0.005))
    paper = load_scenario(PAPER).vehicle
    uneven = dataclasses.replace(
        paper, hydrostatics=dataclasses.replace(paper.hydrostatics, gm_transverse_m=0.05)
    )
    lowered = resolve_plant(PlantConfig(cb_offset_m=(0, 0, 0.01)), uneven, "s.yaml", Path("."))
    hs = lowered.vehicle.hydrostatics
    assert (hs.gm_transverse_m, hs.gm_longitudinal_m) == pytest.approx((0.04, 0.02))
    with pytest.raises(ConfigError, match=r"s\.yaml: plant\.cb_offset_m: expected a vertical"):
        resolve_plant(PlantConfig(cb_offset_m=(0.01, 0, 0)), uneven, "s.yaml", Path("."))
