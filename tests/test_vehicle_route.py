"""docs/vehicles.md §2-3 followed literally with two vehicles the project never shipped: a
5-output hovering AUV (roll passive) and a 6-output work-class ROV (every DOF commanded),
each over `base: paper_docking.yaml` with only what the page says to restate. The paper's
raw weights and PID numbers belong to its vehicle: here they give way to Bryson's rule and
derived gains, with a warning each; the scenarios load and (slow) dock. Also: scale notes
only for settings the vehicle uses, a too-fast lag for the truncated series refused, and a
missing vehicle file named with the scenario and its key."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest
import yaml

from uuv_casadi.cli import main
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.controller.pid import derived_gains
from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.solvers import Execution
from uuv_casadi.formulation.weights import WeightRule
from uuv_casadi.model.derived import max_generalised_force
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.reporting import mission_metrics
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.resolved import scale_notes, unused_by
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import PAPER, ROOT

#: A hovering AUV of the size of published ones (2.4 m x 0.5 m, six 150 N thrusters on the
#: centre line, axisymmetric hull): surge, sway, heave, pitch, yaw commanded, roll passive.
AUV = """\
name: hovering_auv
rigid_body: {mass_kg: 350, inertia_kg_m2: [12, 150, 150], length_m: 2.4, diameter_m: 0.5}
hydrostatics: {net_buoyancy_N: 20, gm_longitudinal_m: 0.05, gm_transverse_m: 0.05,
               gravity_m_s2: 9.81, water_density_kg_m3: 1025}
added_mass: {X_udot: -20, Y_vdot: -330, Z_wdot: -330, K_pdot: -2, M_qdot: -160, N_rdot: -160}
linear_damping: {X_u: -40, Y_v: -150, Z_w: -150, K_p: -20, M_q: -150, N_r: -150}
quadratic_damping: {X_uu: -30, Y_vv: -300, Z_ww: -300, K_pp: -5, M_qq: -100, N_rr: -100}
controlled_dofs: [surge, sway, heave, pitch, yaw]
thrusters:
  max_thrust_N: 150
  rated_rpm: 1500
  lag: {gain: 100.0, a1: 20.0, a0: 100.0}   # a critically damped pair at 10 rad/s
  units:
    - {name: main_port, position_m: [-1.2, 0.0, 0.0], direction: [1.0, 0.0, 0.0]}
    - {name: main_stbd, position_m: [-1.2, 0.0, 0.0], direction: [1.0, 0.0, 0.0]}
    - {name: vert_aft, position_m: [-0.8, 0.0, 0.0], direction: [0.0, 0.0, 1.0]}
    - {name: vert_fwd, position_m: [0.9, 0.0, 0.0], direction: [0.0, 0.0, 1.0]}
    - {name: lat_aft, position_m: [-0.85, 0.0, 0.0], direction: [0.0, 1.0, 0.0]}
    - {name: lat_fwd, position_m: [0.95, 0.0, 0.0], direction: [0.0, 1.0, 0.0]}
docking: {rod_tip_m: [0.0, 0.0, 0.75], camera_m: [0.5, 0.0, 0.25]}
"""

_H = 0.7071067811865476
_UNITS = "".join(
    f"    - {{name: T{k}, position_m: [{x}, {y}, {z}], direction: {d}, "
    "forward_max_N: 1500, reverse_max_N: 1200}\n"
    for k, (x, y, z, d) in enumerate([
        (0.9, 0.5, 0.3, [_H, -_H, 0.0]), (0.9, -0.5, 0.3, [_H, _H, 0.0]),
        (-0.9, 0.5, 0.3, [_H, _H, 0.0]), (-0.9, -0.5, 0.3, [_H, -_H, 0.0]),
        (0.7, 0.5, -0.3, [0.0, 0.0, 1.0]), (0.7, -0.5, -0.3, [0.0, 0.0, 1.0]),
        (-0.7, 0.5, -0.3, [0.0, 0.0, 1.0]), (-0.7, -0.5, -0.3, [0.0, 0.0, 1.0]),
    ])
)  # fmt: skip
#: A work-class ROV after uuv_simulator's RexROV2 (mass, inertia, the diagonal of its added
#: mass, damping, buoyancy and CB); eight vectored thrusters (assumed, 1500 / 1200 N, the
#: horizontal four at 45 deg), every DOF commanded. Its units are T0 ... T7.
ROV = f"""\
name: work_class_rov
rigid_body: {{mass_kg: 1862.87, inertia_kg_m2: [525.39, 794.2, 691.23], length_m: 2.6,
             diameter_m: 1.6}}
hydrostatics: {{net_buoyancy_N: 263, cb_m: [0.0, 0.0, -0.3], gravity_m_s2: 9.81,
               water_density_kg_m3: 1028}}
added_mass: {{X_udot: -779.79, Y_vdot: -1222, Z_wdot: -3659.9, K_pdot: -534.9,
             M_qdot: -842.69, N_rdot: -224.32}}
linear_damping: {{X_u: -74.82, Y_v: -69.48, Z_w: -728.4, K_p: -268.8, M_q: -309.77, N_r: -105}}
quadratic_damping: {{X_uu: -748.22, Y_vv: -992.53, Z_ww: -1821.01, K_pp: -672, M_qq: -1000,
                    N_rr: -500}}
controlled_dofs: [surge, sway, heave, roll, pitch, yaw]
thrusters:
  rated_rpm: 1500
  lag: {{gain: 400.0, a1: 40.0, a0: 400.0}}   # a critically damped pair at 20 rad/s
  units:
{_UNITS}docking: {{rod_tip_m: [0.0, 0.0, 1.1], camera_m: [0.5, 0.0, 0.8]}}
"""

#: What docs/vehicles.md §2 says to restate, nothing more: the base, the vehicle and
#: station files, the start, the current, the station's motion, the sensors' noise, the
#: mission's geometry, the metric band, and `discretisation: exact` (a lag fast against dt).
ROUTE = """\
base: {paper}
vehicle: {vehicle}
mothership: {mothership}
mpc:
  phases:
    long: {{discretisation: exact}}
    short: {{discretisation: exact}}
simulation:
  uuv_start: {{position_m: [0.0, 0.0, 6.0], heading_deg: 0.0}}
  current: {{direction_deg: 45, speed_kn: 0.5}}
  mothership_motion:
    kind: prescribed
    prescribed:
      x: "5 + 0.0082*t + 0.000006*t**2"
      y: "5 + 0.0082*t + 0.000006*t**2"
      z: "12 - sin(0.008*t + 300)"
      psi: "radians(0.23*t)"
sensors:
  usbl: {{noise_base_m: 0.1, noise_per_m: 0.005}}
  optical: {{max_range_m: 15.0, noise_m: 0.03, outlier_size_m: 3.0}}
  navigation: {{position_noise_m: 0.02, depth_noise_m: 0.01, velocity_noise_m_s: 0.005}}
mission:
  switch_xy_threshold_m: 1.0
  long_range_offset_m: 5.0
  hover_offset_m: 2.0
  descent_band_m: 2.5
  final_threshold_m: 0.6
  align_tolerance_m: 0.5
  success_xy_m: 0.5
metrics:
  position_m: 0.5
"""

VEHICLES = {"auv": AUV, "rov": ROV}
#: Each vehicle's surge authority, from its thrusters alone [N]: the AUV's two 150 N mains;
#: the ROV's four horizontal units at 45 deg, each held to its 1200 N reverse limit.
SURGE_AUTHORITY = {"auv": 2 * 150.0, "rov": 4 * 1200.0 * _H}


def _route(folder: Path, name: str, text: str | None = None, exact: bool = True) -> Path:
    """The scenario of docs/vehicles.md §2 for vehicle `name` (its file written beside it)."""
    (folder / f"{name}.yaml").write_text(VEHICLES[name] if text is None else text)
    mothership = ROOT / "models" / "mothership.yaml"
    route = ROUTE.format(paper=PAPER, vehicle=f"{name}.yaml", mothership=mothership)
    if not exact:
        route = route.replace("    long: {discretisation: exact}\n", "    long: {}\n")
    path = folder / f"route_{name}.yaml"
    path.write_text(route)
    return path


def _notes(vehicle: str) -> list[str]:
    theirs = f"for paper_docking.yaml's vehicle (han2025_uuv.yaml), not this one ({vehicle})"
    return [
        f"mpc.phases.long.weights, mpc.phases.short.weights: raw weights written {theirs}: "
        "Bryson's rule applies instead (the default, weights: {kind: bryson}); state weights "
        "to choose",
        f"controllers.pid.x, y, z, theta, psi, max_force: stated {theirs}: derived from this "
        "vehicle instead (as `vehicle`); state them to choose",
    ]


@pytest.mark.parametrize("name", ["auv", "rov"])
def test_the_route_flies_bryson_weights_and_derived_gains_and_says_so(tmp_path, name):
    """Bryson's rule with its defaults (acceptable errors 1 m, pitch the phase's 5 deg limit,
    roll 18 deg without one, yaw 8 deg; moves 3 % of each input's authority), the PID's
    gains and limits derived, and the two warnings; no other warning."""
    scenario = load_scenario(_route(tmp_path, name))
    assert list(scenario.warnings) == _notes(f"{name}.yaml")
    layout = control_layout(scenario.vehicle)
    assert len(layout.outputs.names) == {"auv": 5, "rov": 6}[name]
    authority = list(max_generalised_force(scenario.vehicle).values())
    acceptable = {"x": 1.0, "y": 1.0, "z": 1.0, "phi": math.radians(18),
                  "theta": math.radians(5), "psi": math.radians(8)}  # fmt: skip
    for spec in scenario.mpc.phases.values():
        assert spec.weights.kind is WeightRule.BRYSON
        resolved = spec.resolved_weights(layout, authority)
        expected = [1 / acceptable[out] ** 2 for out in layout.outputs.names]
        assert resolved.outputs == pytest.approx(expected, rel=1e-12)
        assert resolved.moves[0] == pytest.approx(1 / (0.03 * SURGE_AUTHORITY[name]) ** 2, rel=1e-9)
    pid = scenario.settings.controllers.pid
    assert pid.max_force == "vehicle" and {pid.x, pid.y, pid.z, pid.theta, pid.psi} == {"vehicle"}
    resolved = pid.for_vehicle(scenario.vehicle)
    for axis, gains in derived_gains(scenario.vehicle, layout, pid.dt).items():
        assert getattr(resolved, axis) == gains
    assert resolved.max_force == tuple(authority)


def test_the_papers_vehicle_keeps_the_papers_numbers(tmp_path):
    """A layer naming a copy of the paper's vehicle file (another path, the same bytes)
    flies the paper's raw weights and gains, without a warning: the paper's run is the
    paper's."""
    copy = tmp_path / "han2025_copy.yaml"
    shutil.copyfile(ROOT / "models" / "han2025_uuv.yaml", copy)
    path = tmp_path / "same.yaml"
    path.write_text(f"base: {PAPER}\nvehicle: {copy.name}\n")
    ours, paper = load_scenario(path), load_scenario(PAPER)
    assert ours.warnings == paper.warnings == ()
    assert ours.mpc == paper.mpc
    assert ours.settings.controllers == paper.settings.controllers


def test_restated_weights_stay_and_only_the_left_out_phase_is_noted(tmp_path):
    """A layer that restates the long phase's weights (raw, for its own vehicle) and the x
    gains keeps them; only the short phase and the other PID numbers are replaced."""
    path = _route(tmp_path, "auv")
    path.write_text(
        path.read_text().replace(
            "    long: {discretisation: exact}\n",
            "    long:\n      discretisation: exact\n"
            "      weights: {kind: raw, raw: {outputs: [1, 1, 1, 10, 50], move: 0.01}}\n",
        )
        + "controllers:\n  pid:\n    x: {p: 10.0, i: 0.0, d: 100.0}\n"
    )
    scenario = load_scenario(path)
    weights = {phase.value: spec.weights for phase, spec in scenario.mpc.phases.items()}
    assert weights["long"].kind is WeightRule.RAW and weights["long"].raw.move == 0.01
    assert weights["short"].kind is WeightRule.BRYSON
    assert scenario.warnings[0].startswith("mpc.phases.short.weights: raw weights written for")
    assert scenario.warnings[1].startswith("controllers.pid.y, z, theta, psi, max_force: stated")
    assert scenario.settings.controllers.pid.x.p == 10.0


def test_a_chain_keeps_the_note_and_the_bluerov2_scenarios_need_none(tmp_path):
    """The replacement happens where the vehicle changes; a layer above it changes nothing
    and the warnings stay (once). The shipped BlueROV2 scenarios restate their weights and
    gains, so they get none."""
    middle = _route(tmp_path, "auv")
    top = tmp_path / "top.yaml"
    top.write_text(f"base: {middle.name}\nsimulation: {{seed: 3}}\n")
    assert list(load_scenario(top).warnings) == _notes("auv.yaml")
    for config in ("bluerov2_docking.yaml", "bluerov2_six_thrusters.yaml"):
        warnings = load_scenario(ROOT / "configs" / config).warnings
        assert not [w for w in warnings if "written for" in w or "stated for" in w]


@pytest.mark.parametrize(
    ("name", "keep_long", "message"),
    [
        # the AUV's lag pole -10 1/s at the long phase's 0.25 s, FOH: 1 - 2.5 + 2.5^2 / 2
        ("auv", False, r"route_auv\.yaml: mpc\.phases\.long\.discretisation: expected exact: "
         r"the truncated series is unstable at dt = 0\.25 s for the thruster lag's pole "
         r"-10 1/s \(gain 1\.62 >= 1\)"),
        # the ROV's -20 1/s at the short phase's 0.1 s, ZOH: |1 - 2| = 1, not inside
        ("rov", True, r"mpc\.phases\.short\.discretisation: expected exact: .* dt = 0\.1 s "
         r".* pole -20 1/s \(gain 1 >= 1\)"),
    ],
)  # fmt: skip
def test_a_series_prediction_the_lag_makes_unstable_is_refused(tmp_path, name, keep_long, message):
    """Without `discretisation: exact` the paper's truncated series diverges on a fast lag
    (every QP failed from the first step: `controller_failed` at 2 s): refused at load."""
    path = _route(tmp_path, name, exact=False)
    if keep_long:
        path.write_text(
            path.read_text()
            .replace("    long: {}\n", "    long: {discretisation: exact}\n")
            .replace("    short: {discretisation: exact}\n", "    short: {}\n")
        )
    with pytest.raises(ConfigError, match=message):
        load_scenario(path)


def test_scale_notes_only_for_settings_the_vehicle_uses(tmp_path, capsys):
    """A 120 kg AUV (12x lighter than the paper's, roll passive) over the paper scenario:
    `check` notes the paper-sized lengths neither file states (the acceptable errors of the
    Bryson weights that replaced the paper's raw ones), but no PID setting: the gains are
    derived from this vehicle (`vehicle`), and it has no roll loop at all."""
    small = AUV.replace("mass_kg: 350", "mass_kg: 120")
    path = _route(tmp_path, "auv", text=small)
    assert main(["check", str(path)]) == 0
    notes = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("note: ")]
    scaled = [ln for ln in notes if "tuned for a vehicle of 1440 kg" in ln]
    x_m = "mpc.phases.long.weights.bryson.acceptable_error.x_m"
    assert f"note: {x_m} left to its default 1.0, tuned for a vehicle of 1440 kg (this one: " \
        "120 kg, 12x lighter)" in scaled  # fmt: skip
    assert not [ln for ln in scaled if "controllers.pid." in ln], scaled
    scenario = load_scenario(path)
    unused = unused_by(scenario.vehicle)
    assert "controllers.pid.phi" in unused and "controllers.pid.theta" not in unused
    settings = load_scenario(PAPER).settings  # the paper's PID states no phi: "vehicle"
    paper = load_scenario(PAPER).vehicle
    lines = scale_notes(settings, {}, 120.0, 1440.0, paper)
    assert lines and not [ln for ln in lines if ln.startswith("controllers.pid.phi ")]


@pytest.mark.parametrize("key", ["vehicle", "mothership"])
@pytest.mark.parametrize("layered", [False, True], ids=["plain", "over_a_base"])
def test_a_missing_model_file_is_named_with_the_scenario_and_key(tmp_path, capsys, key, layered):
    """`<scenario>: vehicle: ../models/nope.yaml: no such file`, exit 2, one line."""
    path = tmp_path / "configs" / "x.yaml"
    path.parent.mkdir()
    if layered:
        text = f"base: {PAPER}\n{key}: ../models/nope.yaml\n"
    else:
        data = yaml.safe_load(PAPER.read_text())
        data["vehicle"] = str(ROOT / "models" / "han2025_uuv.yaml")
        data["mothership"] = str(ROOT / "models" / "mothership.yaml")
        data[key] = "../models/nope.yaml"
        text = yaml.safe_dump(data)
    path.write_text(text)
    expected = f"{path}: {key}: ../models/nope.yaml: no such file"
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    assert str(caught.value) == expected
    assert main(["check", str(path)]) == 2
    assert capsys.readouterr().err == f"uuv-casadi: error: {expected}\n"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["auv", "rov"])
def test_the_route_docks(tmp_path, name):
    """Each vehicle docks on the page's scenario (the MPC in CasADi's VM: the numbers of
    the generated C, nothing to compile), within the paper's 0.5 m, inside its limits."""
    scenario = load_scenario(_route(tmp_path, name))
    kind = ControllerKind.QLPV_MPC
    controller = build_controller(scenario, kind, Execution.CASADI)
    try:
        result = run_mission(scenario, controller, kind)
    finally:
        controller.close()
    assert result.success, (result.failure_cause, result.events[-3:])
    metrics = mission_metrics(scenario, result)
    assert metrics["max_constraint_violation"] < 1e-6 and result.solver_failures == 0
    docked = [e for e in result.events if e["kind"] == "docked"][-1]
    assert max(abs(e) for e in docked["xy_error_m"]) < 0.5


def test_a_step_test_files_missing_vehicle_is_named_too(tmp_path, capsys):
    path = tmp_path / "configs" / "steps.yaml"
    path.parent.mkdir()
    path.write_text(f"base: {ROOT / 'configs' / 'bluerov2_step_test.yaml'}\n"
                    "vehicle: ../models/nope.yaml\n")  # fmt: skip
    for command in ("steptest", "check"):
        assert main([command, str(path)]) == 2
        assert capsys.readouterr().err == (
            f"uuv-casadi: error: {path}: vehicle: ../models/nope.yaml: no such file\n"
        )


@pytest.mark.parametrize(("tau", "refused"), [(0.2, False), (0.05, True)])
def test_a_first_order_lag_keeps_the_series_while_it_is_stable(tmp_path, tau, refused):
    """UWSim's 0.2 s time constant (pole -5 1/s): FOH at 0.25 s maps it to
    1 - 1.25 + 1.25^2 / 2 = 0.53, stable, and the paper's series is kept; uuv_simulator's
    0.05 s (-20 1/s) to 1 - 5 + 12.5 = 8.5: refused."""
    text = AUV.replace("{gain: 100.0, a1: 20.0, a0: 100.0}", f"{{time_constant_s: {tau}}}")
    path = _route(tmp_path, "auv", text=text, exact=False)
    path.write_text(path.read_text().replace("short: {discretisation: exact}", "short: {}"))
    if refused:
        with pytest.raises(ConfigError, match=r"pole -20 1/s \(gain 8\.5 >= 1\)"):
            load_scenario(path)
    else:
        phases = load_scenario(path).mpc.phases.values()
        assert {spec.discretisation.value for spec in phases} == {"series"}
