"""Vehicles beyond the paper's: the shipped BlueROV2 files, the passive-rotation check
against hand-derived moments, and the refusal of a vehicle that would capsize."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import pytest
import yaml

from uuv_casadi.errors import ConfigError
from uuv_casadi.mission.speeds import mission_speeds
from uuv_casadi.mission.state_machine import MissionConfig
from uuv_casadi.model.authority import HEEL_WARNING_DEG, authority_findings, passive_moments
from uuv_casadi.model.derived import summary
from uuv_casadi.model.layout import DOF_NAMES
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario

from .conftest import MOTHERSHIP_FILE, PAPER, ROOT

HEAVY = ROOT / "models" / "bluerov2_heavy.yaml"
SIX = ROOT / "models" / "bluerov2.yaml"


@pytest.fixture(scope="module")
def heavy():
    return load_vehicle(HEAVY)


def test_the_shipped_vehicles_control_what_their_thrusters_can(vehicle, heavy):
    assert control_layout(vehicle).controlled == (0, 1, 2, 4, 5)  # the paper's five
    assert control_layout(heavy).controlled == tuple(range(6))
    six = control_layout(load_vehicle(SIX))
    assert [DOF_NAMES[d] for d in six.controlled] == ["surge", "sway", "heave", "roll", "yaw"]
    assert six.passive_predicted == (4,) and six.state.names[3] == "p"


def test_the_paper_vehicle_has_no_passive_moment(vehicle):
    """Thrusters on the centre line and Y_vdot = Z_wdot: nothing acts on its roll."""
    (roll,) = passive_moments(vehicle)
    assert roll.name == "roll" and roll.moment(2.0) == 0.0
    assert authority_findings(vehicle, 2.0) == ([], [])


def test_passive_roll_moments_are_the_munk_moment(heavy):
    """The Heavy with roll passive: its allocation cancels every roll moment of the thrust
    (the vertical pairs can), leaving the Munk moment (Z_wdot - Y_vdot) v w, largest at
    v = w = U / sqrt(2): |Z_wdot - Y_vdot| U^2 / 2 against B |z_b| (TA1: CB 1 cm above CG)."""
    passive = dataclasses.replace(heavy, controlled_dofs=("surge", "sway", "heave", "pitch", "yaw"))
    (roll,) = passive_moments(passive)
    munk = abs(heavy.added_mass.Z_wdot - heavy.added_mass.Y_vdot) / 2
    assert roll.per_speed_squared == pytest.approx(munk, rel=1e-12)
    assert abs(roll.constant_Nm) < 1e-12 and abs(roll.per_speed) < 1e-12
    assert roll.restoring_Nm == pytest.approx(heavy.buoyancy_N * 0.01, rel=1e-12)
    assert roll.capsize_speed_m_s() == pytest.approx(math.sqrt(roll.restoring_Nm / munk), rel=1e-9)
    errors, _ = authority_findings(passive, 0.5)
    assert len(errors) == 1 and "passive roll would capsize" in errors[0]


def _low_mains(vehicle, verticals_x: float | None):
    """The paper's vehicle with its mains 0.3 m below the origin and pitch passive; the
    vertical tunnels moved to x = verticals_x (None: where they are)."""

    def moved(u):
        if u.name in ("T1", "T2"):
            return dataclasses.replace(u, position_m=(u.position_m[0], 0.0, 0.3))
        if u.name in ("T3", "T4") and verticals_x is not None:
            return dataclasses.replace(u, position_m=(verticals_x, 0.0, 0.0))
        return u

    units = tuple(moved(u) for u in vehicle.thrusters.units)
    return dataclasses.replace(
        vehicle,
        thrusters=dataclasses.replace(vehicle.thrusters, units=units),
        controlled_dofs=("surge", "sway", "heave", "yaw"),
        predicted_dofs=("pitch",),
    )


def test_passive_pitch_through_the_allocation_is_counted(vehicle):
    """A surge force F from mains 0.3 m below the origin is also a pitch moment 0.3 F. With
    both vertical tunnels at x = 0 nothing can cancel it: at speed U the mains carry
    F = |X_u| U + |X_uu| U^2, so Q = 0.3 F + |X_udot - Z_wdot| U^2 / 2 (Munk). With the
    tunnels where they are, their differential thrust cancels it: Q is the Munk moment."""
    speed = 1.0
    drag = abs(vehicle.linear_damping.X_u) * speed + abs(vehicle.quadratic_damping.X_uu) * speed**2
    munk_xz = abs(vehicle.added_mass.X_udot - vehicle.added_mass.Z_wdot) / 2 * speed**2
    (pitch,) = (p for p in passive_moments(_low_mains(vehicle, 0.0)) if p.name == "pitch")
    assert pitch.moment(speed) == pytest.approx(0.3 * drag + munk_xz, rel=1e-12)
    (pitch,) = (p for p in passive_moments(_low_mains(vehicle, None)) if p.name == "pitch")
    assert pitch.moment(speed) == pytest.approx(munk_xz, rel=1e-9)


def test_a_small_margin_is_a_warning(heavy):
    six = load_vehicle(SIX)
    (pitch,) = passive_moments(six)
    speed = 0.5
    heel = pitch.heel_deg(speed)
    assert heel is not None and heel > HEEL_WARNING_DEG
    errors, warnings = authority_findings(six, speed)
    assert errors == [] and len(warnings) == 1 and f"static heel {heel:.1f} deg" in warnings[0]
    assert authority_findings(heavy, speed) == ([], [])  # nothing passive


def _scenario_with(tmp_path, vehicle_text: str, weights: list[float] | None = None):
    """The paper scenario flown by another vehicle (`weights`: its output weights)."""
    vehicle_path = tmp_path / "vehicle.yaml"
    vehicle_path.write_text(vehicle_text)
    data = yaml.safe_load(PAPER.read_text())
    data["vehicle"], data["mothership"] = str(vehicle_path), str(MOTHERSHIP_FILE)
    for phase in data["mpc"]["phases"].values():
        phase["discretisation"] = "exact"  # the T200 lag is too fast for the paper's series
        raw = phase["weights"]["raw"]
        raw["outputs"] = weights or raw["outputs"]
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path, vehicle_path


def test_a_capsizing_vehicle_is_refused_at_load_in_one_line(tmp_path):
    text = HEAVY.read_text().replace(
        "controlled_dofs: [surge, sway, heave, roll, pitch, yaw]",
        "controlled_dofs: [surge, sway, heave, pitch, yaw]",
    )
    path, vehicle_path = _scenario_with(tmp_path, text)
    with pytest.raises(
        ConfigError, match=r"controlled_dofs: passive roll would capsize at 0.49 m/s"
    ):
        load_scenario(path)
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "check", str(path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert str(vehicle_path) in line and "1.35 N m" in line and "control roll" in line


def test_check_warns_of_a_small_margin(tmp_path):
    path, _ = _scenario_with(tmp_path, SIX.read_text(), [1.0, 1.0, 1.0, 10.0, 10.0, 50.0])
    small, step = load_scenario(path).warnings  # the approach's margin; a step's top speed
    assert small.startswith("pitch is passive") and "approaching, forward or reversing" in small
    assert step.startswith("passive pitch may pitch over") and "top heave speed 1.40" in step
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "check", str(path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert "warning: pitch is passive" in proc.stderr


def _heavy_roll_passive(tmp_path, **mission):
    """The Heavy with roll left passive (an equilibrium only below 0.48 m/s) over the
    paper scenario, its mission's speeds replaced by `mission`."""
    text = HEAVY.read_text().replace(
        "controlled_dofs: [surge, sway, heave, roll, pitch, yaw]",
        "controlled_dofs: [surge, sway, heave, pitch, yaw]",
    )
    path, vehicle_path = _scenario_with(tmp_path, text)
    data = yaml.safe_load(path.read_text())
    data["mission"].update(mission)
    path.write_text(yaml.safe_dump(data))
    return path, vehicle_path


#: Mission speeds under which the Heavy with roll passive holds in the paper's current
#: (0.29 m/s with the station): every leg at most 0.39 m/s through the water, < 0.48.
_SLOW = {"approach_speed_m_s": 0.1, "acquire_climb_rate_m_s": 0.1, "descent_rate_m_s": 0.05}


@pytest.mark.parametrize(
    ("mission", "what"),
    [
        ({"acquire_climb_rate_m_s": 0.3}, "climbing in ACQUIRE"),
        ({"descent_rate_m_s": 0.25}, "descending"),
        ({"approach_speed_m_s": 0.25}, "approaching, forward or reversing"),
    ],
)
def test_the_check_covers_every_speed_the_mission_asks_for(tmp_path, mission, what):
    """With every leg slow the roll holds (a warning: a heel of 54 deg); one fast leg, a
    0.3 m/s climb in ACQUIRE, a 0.25 m/s descent or approach, is refused, naming the leg,
    its speed and up to which speed the roll holds."""
    path, _ = _heavy_roll_passive(tmp_path, **_SLOW)
    assert load_scenario(path).warnings
    path, _ = _heavy_roll_passive(tmp_path, **{**_SLOW, **mission})
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert f"through the water ({what}" in message
    assert "an equilibrium only below 0.48 m/s, in any direction" in message
    assert "control roll" in message


def test_the_wording_reads_right(vehicle):
    """A rotation nothing can overturn has an equilibrium at every speed (not "goes over at
    no speed"); one with a speed limit states it and the direction it holds for."""
    (roll,) = passive_moments(vehicle)
    text = roll.describe(0.5)
    assert "an equilibrium at every speed" in text and "no speed" not in text
    passive = dataclasses.replace(
        load_vehicle(HEAVY), controlled_dofs=("surge", "sway", "heave", "pitch", "yaw")
    )
    (roll,) = passive_moments(passive)
    assert "no equilibrium there; an equilibrium only below 0.48 m/s" in roll.describe(0.5)
    heel = math.degrees(math.asin(roll.per_speed_squared * 0.25**2 / roll.restoring_Nm))
    assert f"static heel {heel:.1f} deg" in roll.describe(0.25)


def _model_show(path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "model", "show", str(path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip


def test_model_show_refuses_what_capsizes_at_rest_and_states_the_speed_otherwise(tmp_path):
    """docs/vehicles.md and model.md: `model show` refuses (exit 2, one line) a vehicle
    that has no upright equilibrium at rest, a speed every mission flies; for one that
    has it only below some speed it prints that speed (exit 0), the speed `check` and `run`
    refuse a mission beyond."""
    path, vehicle_path = _heavy_roll_passive(tmp_path)
    shown = _model_show(vehicle_path)
    assert shown.returncode == 0
    assert "an equilibrium only below 0.48 m/s" in shown.stdout
    with pytest.raises(ConfigError, match=r"an equilibrium only below 0\.48 m/s"):
        load_scenario(path)
    top_heavy = tmp_path / "top_heavy.yaml"
    stated = "cg_m: [0.0, 0.0, 0.02]"
    text = SIX.read_text()
    assert stated in text
    top_heavy.write_text(text.replace(stated, "cg_m: [0.0, 0.0, -0.01]"))
    shown = _model_show(top_heavy)
    assert shown.returncode == 2 and shown.stdout == "" and "Traceback" not in shown.stderr
    (line,) = shown.stderr.strip().splitlines()
    assert f"{top_heavy}: controlled_dofs: passive pitch would pitch over at rest" in line
    assert "a_z = -1.13 N m is not positive" in line and "control pitch" in line
    scenario, _ = _scenario_with(tmp_path, top_heavy.read_text(), [1.0, 1.0, 1.0, 10.0, 10.0, 50.0])
    with pytest.raises(ConfigError, match=r"no upright equilibrium even at rest"):
        load_scenario(scenario)


def test_the_documented_refusal_is_the_one_printed(tmp_path):
    path, vehicle_path = _heavy_roll_passive(tmp_path)
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    message = str(caught.value).removeprefix(f"{vehicle_path}: ")
    assert message in (ROOT / "docs" / "model.md").read_text()


def test_the_mission_speeds_are_its_legs():
    """Each leg is the water's and the station's share plus its own speed; a step's is the
    top speed `model show` prints for that axis."""
    six = load_vehicle(SIX)
    top = summary(six)["max_speed"]
    mission = MissionConfig(approach_speed_m_s=0.2, acquire_climb_rate_m_s=0.3)
    speeds = mission_speeds(mission, 0.4, six)
    steady = {s.what.split(":")[0]: s.speed_m_s for s in speeds if s.steady}
    assert steady == pytest.approx(
        {"approaching, forward or reversing": 0.6, "climbing in ACQUIRE": 0.7, "descending": 0.45},
        abs=1e-12,
    )
    (step,) = [s for s in speeds if not s.steady]
    assert step.speed_m_s == pytest.approx(0.4 + top["w"], rel=1e-12)
    assert "long_range_offset_m" in step.what
    governed = dataclasses.replace(mission, approach_speed_m_s=None)
    steps = [s for s in mission_speeds(governed, 0.4, six) if not s.steady]
    assert [s.speed_m_s for s in steps] == pytest.approx(
        [0.4 + max(top["u"], top["v"]), 0.4 + top["w"]], rel=1e-12
    )
